/**
 * The comments' trust in the window (issue 33): each change to the document's comments checked
 * in order against its author's signature (authorship.ts), what is shown kept as its author last
 * signed it, a change its author did not sign put back where this window may write, and which key
 * holds each author name (nameBinding.ts). The Comments section renders what it hands on.
 */
import type * as Y from 'yjs';
import { changedRoots } from '../../shared/scene/changes.ts';
import { readScene, restoreComment, type Comment } from '../../shared/scene/sceneDoc.ts';
import { verifyComment, type Authorship } from '../../shared/trust/authorship.ts';
import { fingerprint } from '../../shared/trust/keys.ts';
import { nameHolders } from '../../shared/trust/nameBinding.ts';
import { fromB64url } from '../../shared/trust/bytes.ts';
import type { Session } from './session.ts';

/**
 * What is shown: each comment as its author last signed it (see the header). Every change to the
 * document's comments is checked, in order (a comment whose content is unchanged is not verified
 * again); a change its author did not sign is refused and, where this window may write, the
 * signed version put back. `shown` is handed what is to be shown after each check.
 */
export function createCommentChecks(s: Session, shown: (next: Record<string, Comment>) => void) {
  const authorship: Record<string, Authorship> = {};
  const signed = new Map<string, Comment>(); // the last verified version of each id
  const prints = new Map<string, string>();
  let refusedChanges = 0;
  const restoreOrigin = { restore: true }; // not this user's edit: undo does not track it
  const checked = new Map<string, { key: string; a: Authorship }>();
  const holders = new Map<string, string>(); // each author name's key here (nameBinding.ts)
  let checking = Promise.resolve();
  const check = () => {
    checking = checking.then(async () => {
      const raw = readScene(s.doc).state.comments;
      const next: Record<string, Comment> = {};
      const restore: [string, Comment][] = [];
      for (const [id, c] of Object.entries(raw)) {
        // A comment whose content is what was last checked is not verified again: a change to
        // one comment costs one signature check, not one per comment in the session.
        const key = JSON.stringify(c);
        let a = checked.get(id)?.key === key ? checked.get(id)!.a : undefined;
        if (!a) checked.set(id, { key, a: (a = await verifyComment(id, c)) });
        if (a === 'verified') {
          signed.set(id, c);
          next[id] = c;
          authorship[id] = a;
          if (c.authorKey && !prints.has(c.authorKey))
            prints.set(c.authorKey, await fingerprint(fromB64url(c.authorKey)));
        } else if (a === 'unsigned' && !signed.has(id)) {
          next[id] = c;
          authorship[id] = a;
        } else if (signed.has(id)) {
          // A change its author did not sign: show, and put back, the signed version.
          refusedChanges++;
          next[id] = signed.get(id)!;
          restore.push([id, signed.get(id)!]);
        } else refusedChanges++; // never verified: not shown
      }
      for (const [id, c] of signed)
        if (!(id in raw)) {
          refusedChanges++; // removed by someone: its author's comment stays
          next[id] = c;
          restore.push([id, c]);
        }
      if (s.canWrite()) for (const [id, c] of restore) restoreComment(s.doc, id, c, restoreOrigin);
      for (const id of Object.keys(authorship)) if (!(id in next)) delete authorship[id];
      holders.clear();
      for (const [k, v] of nameHolders(
        Object.entries(next)
          .filter(([id, c]) => authorship[id] === 'verified' && c.authorKey)
          .map(([id, c]) => ({ id, author: c.author, authorKey: c.authorKey!, time: c.time })),
      ))
        holders.set(k, v);
      shown(next);
    });
  };
  const cs = s.doc.getMap('comments');
  s.doc.on('afterTransaction', (tr: Y.Transaction) => {
    if (!changedRoots(s.doc, tr).has('comments')) return;
    // This user's own removal (an undo of their comment) is theirs to make.
    if (tr.local && tr.origin !== restoreOrigin)
      for (const id of [...signed.keys()]) if (!cs.has(id)) signed.delete(id);
    check();
  });
  return { check, authorship, prints, holders, refusedChanges: () => refusedChanges };
}
