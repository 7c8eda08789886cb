/**
 * Signed authorship of comments. Each user has an identity key pair (Ed25519) kept on their
 * device; a comment carries the author's public key and a signature over all its content, and
 * its id begins with a tag of that key, so a comment cannot be taken over by re-signing it with
 * another key (the id would no longer match) nor edited without the author's key (the signature
 * would fail).
 *
 *   id      = base64url(SHA-256(authorKey)[0..9]) (12 chars) · 12 random base64url chars
 *   signed  = JSON ["atrium/v2 comment", id, author, text, time, phase, anchor, camera, parent,
 *                   authorKey, status, edited]
 *
 * (v1, without status and edited, still verifies an open, never edited comment signed before
 * edits existed.) An edit, a resolving reply's status and a deletion (a signed tombstone) are
 * new signed versions under the same id: only the author's key can make them.
 *
 * `verifyComment` says what a reader may trust: 'verified' (the key's signature, the id's tag),
 * 'unsigned' (no key: a comment from before signatures, shown as unverified) or 'forged'.
 */
import type { Comment } from '../schema/fields.ts';
import { fromB64url, randomBytes, toB64url, utf8, type Bytes } from './bytes.ts';
import { importVerifyKey, signBytes, verifyBytes } from './keys.ts';

type Key = Awaited<ReturnType<typeof globalThis.crypto.subtle.importKey>>;
export type Authorship = 'verified' | 'unsigned' | 'forged';

export interface Identity {
  /** The private key (non-extractable where the platform stores it so). */
  sign: Key;
  /** The public key, raw, base64url. */
  publicKey: string;
}

/** A comment id's tag: the first KEY_TAG_BYTES of the SHA-256 of the author's key, base64url. */
export const KEY_TAG_BYTES = 9;
async function keyTag(publicKey: string): Promise<string> {
  const h = new Uint8Array(await globalThis.crypto.subtle.digest('SHA-256', fromB64url(publicKey)));
  return toB64url(h.slice(0, KEY_TAG_BYTES));
}

/** A fresh comment id for this author. */
export async function commentIdFor(publicKey: string): Promise<string> {
  return `${await keyTag(publicKey)}${toB64url(randomBytes(9))}`;
}

/** The bytes a comment's signature covers (v1: before status and edits existed). */
export const signedBytes = (id: string, c: Comment, version: 1 | 2 = 2): Bytes => {
  const v1 = [id, c.author, c.text, c.time, c.phase, c.anchor, c.camera, c.parent, c.authorKey];
  return utf8(
    JSON.stringify(
      version === 1
        ? ['atrium/v1 comment', ...v1]
        : ['atrium/v2 comment', ...v1, c.status, c.edited],
    ),
  );
};

/** The comment with this identity's key and signature. */
export async function signComment(
  me: Identity,
  id: string,
  c: Omit<Comment, 'authorKey' | 'sig' | 'status' | 'edited'> &
    Partial<Pick<Comment, 'status' | 'edited'>>,
): Promise<Comment> {
  const withKey: Comment = {
    status: 'open',
    edited: null,
    ...c,
    authorKey: me.publicKey,
    sig: null,
  };
  const sig = await signBytes(me.sign, signedBytes(id, withKey));
  return { ...withKey, sig: toB64url(sig) };
}

const verifyKeys = new Map<string, Promise<Key>>();
export async function verifyComment(id: string, c: Comment): Promise<Authorship> {
  if (!c.authorKey && !c.sig) return 'unsigned';
  if (!c.authorKey || !c.sig) return 'forged';
  try {
    if (!id.startsWith(await keyTag(c.authorKey))) return 'forged';
    let key = verifyKeys.get(c.authorKey);
    if (!key) verifyKeys.set(c.authorKey, (key = importVerifyKey(fromB64url(c.authorKey))));
    const sig = fromB64url(c.sig);
    if (await verifyBytes(await key, sig, signedBytes(id, c))) return 'verified';
    const legacy = c.status === 'open' && c.edited === null;
    return legacy && (await verifyBytes(await key, sig, signedBytes(id, c, 1)))
      ? 'verified'
      : 'forged';
  } catch {
    return 'forged';
  }
}

/** A new identity (non-extractable private key). */
export async function newIdentity(): Promise<Identity & { privateKey: Key; publicKeyObj: Key }> {
  const pair = (await globalThis.crypto.subtle.generateKey({ name: 'Ed25519' }, false, [
    'sign',
    'verify',
  ])) as { privateKey: Key; publicKey: Key };
  const raw = new Uint8Array(await globalThis.crypto.subtle.exportKey('raw', pair.publicKey));
  return {
    sign: pair.privateKey,
    publicKey: toB64url(raw),
    privateKey: pair.privateKey,
    publicKeyObj: pair.publicKey,
  };
}
