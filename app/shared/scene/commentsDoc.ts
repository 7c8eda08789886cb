/**
 * The scene document's comments: one Y.Map per comment under a random id in the `comments` map,
 * its fields (and the `Comment` type derived from them) in schema/fields.ts (COMMENT_FIELDS); a
 * validating reader and the writers. Signing and its checks are trust/authorship.ts's; the
 * panels are app/renderer/collab's.
 */
import * as Y from 'yjs';
import {
  cleanName,
  COMMENT_FIELDS,
  ID_RE,
  isValid,
  MAX_COMMENTS,
  type Comment,
  type Field,
} from '../schema/fields.ts';
import { assertScene as assert, checkPatch } from './patch.ts';

export type { Comment } from '../schema/fields.ts';

/** A comment as a writer gives it: unsigned when the key and signature are left out. */
export type NewComment = Omit<Comment, 'authorKey' | 'sig' | 'status' | 'edited'> &
  Partial<Pick<Comment, 'authorKey' | 'sig' | 'status' | 'edited'>>;

export function readComments(doc: Y.Doc, q: string[]): Record<string, Comment> {
  const comments: Record<string, Comment> = {};
  // Sorted ids: map iteration order is local, the state must not depend on it. Every valid
  // comment is read: the cap is the writer's (new comments are refused past it), so comments
  // written first are never pushed out by others whose ids sort before them.
  for (const id of [...doc.getMap<unknown>('comments').keys()].sort()) {
    const c = readComment(doc, id);
    if (c) comments[id] = c;
    else q.push(`comments.${id.slice(0, 40)}`);
  }
  return comments;
}

/** One comment, validated; null when it is absent or invalid (what the store materializes). */
export function readComment(doc: Y.Doc, id: string): Comment | null {
  const v = doc.getMap<unknown>('comments').get(id);
  const c = v instanceof Y.Map ? (v.toJSON() as Record<string, unknown>) : undefined;
  // Comments written before views, signatures, edits or status were stored lack them.
  if (c)
    for (const k of ['camera', 'authorKey', 'sig', 'edited']) if (c[k] === undefined) c[k] = null;
  if (c && c.status === undefined) c.status = 'open';
  const ok =
    !!c &&
    ID_RE.test(id) &&
    Object.entries(COMMENT_FIELDS).every(([k, f]) => isValid(f as Field, c[k]));
  if (!ok) return null;
  return Object.fromEntries(
    Object.keys(COMMENT_FIELDS).map((k) => [k, c[k]]),
  ) as unknown as Comment;
}

/** Add a comment under a fresh random id (ids from different peers never collide). */
export function addComment(
  doc: Y.Doc,
  given: NewComment,
  origin: unknown,
  id = randomId(),
): string {
  const author = typeof given.author === 'string' ? cleanName(given.author) : given.author;
  const c: Comment = {
    authorKey: null,
    sig: null,
    status: 'open',
    edited: null,
    ...given,
    author,
  };
  checkPatch(COMMENT_FIELDS, c, 'comment.');
  for (const k of Object.keys(COMMENT_FIELDS)) assert(k in c, `comment.${k} is missing`);
  assert(
    doc.getMap('comments').size < MAX_COMMENTS,
    `this session holds ${MAX_COMMENTS} comments, the most it keeps: nothing was added (export and start a new session)`,
  );
  doc.transact(() => {
    const m = new Y.Map<unknown>();
    for (const [k, v] of Object.entries(c)) m.set(k, v);
    doc.getMap('comments').set(id, m);
  }, origin);
  return id;
}

/** Put a comment back exactly as it was signed (its author's version, after a forged change). */
export function restoreComment(doc: Y.Doc, id: string, c: Comment, origin: unknown): void {
  doc.transact(() => {
    const m = new Y.Map<unknown>();
    for (const [k, v] of Object.entries(c)) m.set(k, v);
    doc.getMap('comments').set(id, m);
  }, origin);
}

export function deleteComment(doc: Y.Doc, id: string, origin: unknown): void {
  doc.transact(() => doc.getMap('comments').delete(id), origin);
}

function randomId(): string {
  const b = new Uint8Array(12);
  globalThis.crypto.getRandomValues(b);
  return Array.from(b, (x) => x.toString(16).padStart(2, '0')).join('');
}
