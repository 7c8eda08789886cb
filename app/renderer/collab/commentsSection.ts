/**
 * The Comments section: write a comment (author, time, phase, its 3D anchor and the view), reply
 * in threads, open one (its phase and view are restored), export the room's comments as CSV or
 * JSON. Comments are document scope: every peer shows the same threads in the same order.
 * Its author edits or deletes a comment (a new version signed by the same key: a deletion is a
 * signed tombstone, so peers do not put it back); anyone who may write resolves a thread with a
 * signed "Resolved" reply, and a later reply reopens it.
 *
 * Authorship: each comment is signed by its author's device key (identity.ts) and shown with a
 * verified mark and the key's fingerprint, or as unverified (no signature: an older comment). A
 * change to a comment that its author did not sign — an edit, or its removal — is not shown:
 * the last version its author signed is, and an editor's window puts that version back into the
 * document (so nothing is lost, for anyone). A comment that never verified is not shown at all.
 */
import { commentsToCsv, commentsToJson } from '../../shared/scene/commentsExport.ts';
import { cleanName, COMMENT_FIELDS, MAX_COMMENT_CHARS } from '../../shared/schema/fields.ts';
import {
  addComment,
  restoreComment,
  type CameraPose,
  type Comment,
} from '../../shared/scene/sceneDoc.ts';
import { commentIdFor, signComment, type Authorship } from '../../shared/trust/authorship.ts';
import { nameHeldByAnother } from '../../shared/trust/nameBinding.ts';
import { deviceIdentity } from './identity.ts';
import { createCommentNotice } from './commentNotice.ts';
import { el, section } from '../dom/dom.ts';
import type { Session } from './session.ts';
import type { V3 } from '../../shared/math/vec3.ts';
import { createCommentChecks } from './commentChecks.ts';

export interface CommentsSection {
  root: HTMLElement;
  /** The notice of a colleague's new comment (placed over the view). */
  notice: HTMLElement;
  /** The threads as listed, with their numbers and whether each is resolved (the pins'). */
  threads(): { id: string; c: Comment; number: number; resolved: boolean }[];
  /** The comments shown now (valid, and as their authors signed them), by id. */
  readonly comments: Record<string, Comment>;
  /** How each shown comment's authorship checked, by id; and forged changes refused so far. */
  readonly authorship: Record<string, Authorship>;
  readonly refusedChanges: number;
  /** Show where the next comment will be anchored. */
  showAnchor(a: V3 | null): void;
}

/** A thread is resolved when its latest reply resolves it (a later reply reopens it). */
function threadResolved(comments: Record<string, Comment>, id: string): boolean {
  const last = Object.values(comments)
    .filter((r) => r.parent === id && r.status !== 'deleted')
    .sort((a, b) => b.time - a.time)[0];
  return last?.status === 'resolved';
}

/** The threads as the list shows them, numbered: the pins use the same numbers. */
function shownThreads(comments: Record<string, Comment>) {
  // A deleted reply is gone; a deleted thread stays as a placeholder while it has replies.
  const visible = (id: string, c: Comment) =>
    c.status !== 'deleted' ||
    (!c.parent && Object.values(comments).some((r) => r.parent === id && r.status !== 'deleted'));
  return sortedThreads(comments)
    .filter(([id, c]) => visible(id, c))
    .map(([id, c], i) => ({ id, c, number: i + 1, resolved: threadResolved(comments, id) }));
}

/** What a comment's buttons do. */
interface ItemActions {
  open(c: Comment): void;
  edit(id: string): void;
  remove(id: string): void;
  reply(id: string): void;
  /** Resolve the thread, or reopen it when `resolved`. */
  resolve(id: string, resolved: boolean): void;
}

/**
 * One comment of the list: its heading (number, author, phase, time) with its authorship mark,
 * which opens it; its text; Edit and Delete for this user's own; Reply and Resolve (or Reopen) on
 * a thread. A deleted comment is a placeholder.
 */
function commentItem(
  id: string,
  c: Comment,
  number: string,
  v: {
    who: Authorship | undefined;
    /** The author key's fingerprint, once computed. */
    print: string | undefined;
    /** The fingerprint of the key that holds this author name here, when it is another's. */
    nameHolder: string | null;
    /** This device's key wrote it. */
    mine: boolean;
    resolved(): boolean;
  },
  act: ItemActions,
): HTMLLIElement {
  // A peer's name and text are isolated (<bdi>, dir=auto): a bidi override in them (U+202E)
  // cannot reorder the heading's phase, time or mark, nor the list around them.
  const open = el(
    'button',
    { type: 'button', class: 'comment-open', 'data-comment': id, 'data-reads': '' },
    number ? `${number}. ` : '',
    el('bdi', { class: 'comment-author' }, cleanName(c.author)),
    ` · phase ${Math.floor(c.phase) + 1} · ${new Date(c.time).toLocaleString()}`,
  );
  const who = v.who;
  const mark = el(
    'span',
    { class: `authorship ${who ?? ''}`, 'data-authorship': who ?? '' },
    who === 'verified' ? ` ✓ verified · key ${v.print ?? '…'}` : ' (unverified: not signed)',
  );
  if (who === 'verified' && v.nameHolder) {
    // Another key signed under this name first: the name is not this key's to take.
    mark.classList.add('name-clash');
    mark.append(el('strong', {}, ` · not the ${cleanName(c.author)} of key ${v.nameHolder}`));
  }
  open.append(mark);
  open.addEventListener('click', () => act.open(c));
  if (c.status === 'deleted')
    return el('li', { class: 'comment-deleted' }, el('p', {}, '(deleted by its author)'));
  const body = el('p', { class: 'comment-text' }, el('bdi', { dir: 'auto' }, c.text));
  if (c.edited !== null) body.append(el('span', { class: 'comment-edited' }, ' (edited)'));
  if (c.status === 'resolved') body.classList.add('comment-resolution');
  const li = el('li', {}, open, body);
  if (v.mine && c.status === 'open') {
    const edit = el(
      'button',
      { type: 'button', 'aria-label': `Edit comment ${number || id}` },
      'Edit',
    );
    edit.addEventListener('click', () => act.edit(id));
    const del = el(
      'button',
      { type: 'button', 'aria-label': `Delete comment ${number || id}` },
      'Delete',
    );
    del.addEventListener('click', () => act.remove(id));
    li.append(edit, del);
  }
  if (!c.parent) {
    const reply = el('button', { type: 'button' }, 'Reply');
    reply.addEventListener('click', () => act.reply(id));
    const resolved = v.resolved();
    const resolve = el(
      'button',
      { type: 'button', 'aria-label': `${resolved ? 'Reopen' : 'Resolve'} thread ${number}` },
      resolved ? 'Reopen' : 'Resolve',
    );
    resolve.addEventListener('click', () => act.resolve(id, resolved));
    if (resolved) li.classList.add('thread-resolved');
    li.append(reply, resolve);
  }
  return li;
}

export function createCommentsSection(o: {
  session: Session;
  author: () => string;
  host: { phase(): number; anchor(): V3 | null; camera(): CameraPose };
  /** A comment was opened: show its phase and view. */
  onOpen(c: Comment): void;
  /** The comments changed (pins move). */
  onChange(): void;
}): CommentsSection {
  const s = o.session;
  const text = el('textarea', { maxlength: String(MAX_COMMENT_CHARS), rows: '3' });
  const anchorOut = el('output', {}, 'Anchor: click the anatomy');
  const add = el('button', { type: 'button' }, 'Add comment');
  const replyTo = el('output', {}, '');
  let parent: string | null = null;
  const cancelReply = el('button', { type: 'button', hidden: '' }, 'Cancel reply');
  cancelReply.addEventListener('click', () => setReply(null));
  const list = el('ol', { id: 'comment-list', 'aria-label': 'Comment threads' });
  const commentError = el('output', { 'aria-live': 'assertive' }, '');
  function setReply(id: string | null) {
    parent = id;
    replyTo.textContent = id ? 'Replying to a comment' : '';
    cancelReply.hidden = !id;
  }
  const phaseField = COMMENT_FIELDS.phase;
  add.addEventListener('click', () => void (editing ? saveEdit() : addSigned()));
  // Editing one of this user's comments: the text field holds it until Save or Cancel.
  let editing: string | null = null;
  const cancelEdit = el('button', { type: 'button', hidden: '' }, 'Cancel edit');
  cancelEdit.addEventListener('click', () => setEditing(null));
  function setEditing(id: string | null) {
    editing = id;
    text.value = id ? (comments[id]?.text ?? '') : '';
    add.textContent = id ? 'Save edit' : 'Add comment';
    cancelEdit.hidden = !id;
    if (id) text.focus();
  }
  /** A new version of one of this user's comments, signed by their key under the same id. */
  async function resign(id: string, patch: Partial<Comment>) {
    const c = comments[id];
    if (!c) return;
    try {
      const me = await deviceIdentity();
      if (c.authorKey !== me.publicKey) throw new Error('Only its author can change a comment');
      const { authorKey: _k, sig: _s, ...rest } = c;
      const next = await signComment(me, id, {
        ...rest,
        ...patch,
        edited: Math.round(s.clock.now()),
      });
      restoreComment(s.doc, id, next, s.origin);
      commentError.textContent = '';
    } catch (e) {
      commentError.textContent = (e as Error).message;
    }
  }
  async function saveEdit() {
    const t = text.value.trim();
    if (!t) return void (commentError.textContent = 'Write a comment first');
    await resign(editing!, { text: t });
    setEditing(null);
  }
  async function addSigned(status: Comment['status'] = 'open', replyText?: string, to = parent) {
    const t = replyText ?? text.value.trim();
    if (!t) return void (commentError.textContent = 'Write a comment first');
    const c = {
      author: o.author(),
      text: t,
      time: Math.max(0, Math.round(s.clock.now())),
      phase: Math.min(phaseField.max, Math.max(phaseField.min, o.host.phase())),
      anchor: to ? null : o.host.anchor(),
      camera: o.host.camera(),
      parent: to,
      status,
    };
    try {
      const me = await deviceIdentity();
      const id = await commentIdFor(me.publicKey);
      mine.add(id);
      addComment(s.doc, await signComment(me, id, c), s.origin, id);
      if (replyText !== undefined) return; // a resolution: the text field is not its
      text.value = '';
      commentError.textContent = me.persistent
        ? ''
        : 'Your signing key is kept for this page only (this browser refuses local storage)';
      setReply(null);
    } catch (e) {
      commentError.textContent = (e as Error).message;
    }
  }
  const exportCsv = el('button', { type: 'button', 'data-reads': '' }, 'Export comments (CSV)');
  const exportJson = el('button', { type: 'button', 'data-reads': '' }, 'Export comments (JSON)');
  exportCsv.addEventListener('click', () => download(comments, 'csv'));
  exportJson.addEventListener('click', () => download(comments, 'json'));
  const root = section(
    'Comments',
    el('label', {}, 'Comment', text),
    anchorOut,
    replyTo,
    cancelReply,
    add,
    cancelEdit,
    commentError,
    list,
    exportCsv,
    exportJson,
  );

  const actions: ItemActions = {
    open: (c) => o.onOpen(c),
    edit: (id) => setEditing(id),
    remove: (id) => void resign(id, { status: 'deleted', text: '(deleted)', anchor: null }),
    reply(id) {
      setReply(id);
      text.focus();
    },
    resolve: (id, resolved) =>
      void addSigned(resolved ? 'open' : 'resolved', resolved ? 'Reopened' : 'Resolved', id),
  };
  const item = (id: string, c: Comment, number: string) => {
    const holder = c.authorKey
      ? nameHeldByAnother({ author: c.author, authorKey: c.authorKey }, checks.holders)
      : null;
    return commentItem(
      id,
      c,
      number,
      {
        who: checks.authorship[id],
        print: checks.prints.get(c.authorKey ?? ''),
        nameHolder: holder ? (checks.prints.get(holder) ?? '…') : null,
        mine: !!myKey && c.authorKey === myKey,
        resolved: () => threadResolved(comments, id),
      },
      actions,
    );
  };
  function render() {
    list.replaceChildren(
      ...shownThreads(comments).map(({ id, c, number }) => {
        const replies = Object.entries(comments)
          .filter(([, r]) => r.parent === id && r.status !== 'deleted')
          .sort((a, b) => a[1].time - b[1].time || (a[0] < b[0] ? -1 : 1));
        const li = item(id, c, String(number));
        if (replies.length) li.append(el('ol', {}, ...replies.map(([rid, r]) => item(rid, r, ''))));
        return li;
      }),
    );
  }
  // This device's key, once known: its comments get Edit and Delete.
  let myKey: string | null = null;
  void deviceIdentity()
    .then((me) => {
      myKey = me.publicKey;
      render();
    })
    .catch(() => undefined);
  let comments: Record<string, Comment> = {};
  // A colleague's new comment is announced (not those the page opened with, nor this user's own;
  // a batch, as on joining a session that has comments, is announced as one notice).
  const mine = new Set<string>();
  let known: Set<string> | null = null;
  const { notice, announce } = createCommentNotice(o.onOpen);
  const checks = createCommentChecks(s, (next) => {
    // A colleague's: not this window's, nor this user's own from before a reload (its key).
    const arrived = known
      ? Object.keys(next).filter(
          (id) => !known!.has(id) && !mine.has(id) && !(myKey && next[id]!.authorKey === myKey),
        )
      : [];
    known = new Set([...(known ?? []), ...Object.keys(next)]);
    announce(arrived, next);
    if (JSON.stringify(next) === JSON.stringify(comments)) return;
    comments = next;
    render();
    o.onChange();
  });
  checks.check();
  render();
  return {
    root,
    notice,
    threads: () => shownThreads(comments),
    get comments() {
      return comments;
    },
    get authorship() {
      return { ...checks.authorship };
    },
    get refusedChanges() {
      return checks.refusedChanges();
    },
    showAnchor(a) {
      anchorOut.textContent = a
        ? `Anchor: ${a.map((v) => v.toFixed(1)).join(', ')} mm`
        : 'Anchor: click the anatomy';
    },
  };
}

/** Top-level comments by time (ties by id: every peer shows the same order). */
export function sortedThreads(cs: Record<string, Comment>): [string, Comment][] {
  return Object.entries(cs)
    .filter(([, c]) => !c.parent || !cs[c.parent])
    .sort((a, b) => a[1].time - b[1].time || (a[0] < b[0] ? -1 : 1));
}

/** Offer the comments as a file (sorted by time, as the desktop export). */
function download(comments: Record<string, Comment>, format: 'csv' | 'json') {
  const rows = Object.entries(comments)
    .filter(([, c]) => c.status !== 'deleted')
    .sort((x, y) => x[1].time - y[1].time || (x[0] < y[0] ? -1 : 1))
    .map(([id, c]) => ({
      id,
      author: c.author,
      text: c.text,
      time: c.time,
      phase: c.phase,
      parent: c.parent,
      anchor: c.anchor,
    }));
  const body = format === 'csv' ? commentsToCsv(rows) : commentsToJson(rows);
  const a = el('a', {
    href: URL.createObjectURL(
      new Blob([body], { type: format === 'csv' ? 'text/csv' : 'application/json' }),
    ),
    download: `atrium-comments.${format}`,
  });
  a.click();
  setTimeout(() => URL.revokeObjectURL(a.href), 10_000);
}
