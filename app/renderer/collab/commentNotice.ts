/**
 * The notice of a colleague's new comment, over the view: who, which phase, the text (cut at 80
 * characters), Open and dismiss; a batch (joining a session that has comments) is one notice, a
 * resolving reply says the thread was resolved. The Comments section decides what is new.
 */
import type { Comment } from '../../shared/scene/sceneDoc.ts';
import { el } from '../dom/dom.ts';

export function createCommentNotice(onOpen: (c: Comment) => void): {
  notice: HTMLElement;
  announce(ids: string[], all: Record<string, Comment>): void;
} {
  const notice = el('div', { id: 'comment-notice', role: 'status', 'aria-live': 'polite' });
  notice.hidden = true;
  const announce = (ids: string[], all: Record<string, Comment>) => {
    if (!ids.length) return;
    const c = all[ids.at(-1)!]!;
    const open = el('button', { type: 'button' }, 'Open');
    open.addEventListener('click', () => {
      notice.hidden = true;
      onOpen(c);
    });
    const dismiss = el('button', { type: 'button', 'aria-label': 'Dismiss' }, '×');
    dismiss.addEventListener('click', () => (notice.hidden = true));
    const what =
      ids.length === 1 && c.status === 'resolved'
        ? `${c.author} resolved a thread`
        : ids.length === 1
          ? `New comment from ${c.author} (phase ${Math.floor(c.phase) + 1}): “${c.text.length > 80 ? `${c.text.slice(0, 79)}…` : c.text}”`
          : `${ids.length} new comments, the last from ${c.author}`;
    notice.replaceChildren(el('span', {}, what), open, dismiss);
    notice.hidden = false;
  };
  return { notice, announce };
}
