/**
 * The comments' authorship as main's store checks it: the same rule as the window's
 * (app/shared/trust/authorship.ts `verifyComment`: the key's Ed25519 signature over the signed
 * bytes, the id tagged with the key) through node:crypto, synchronously, so the comments table
 * is written in the same transaction as the update that changed it.
 */
import { createHash, createPublicKey, verify, type KeyObject } from 'node:crypto';
import type { Comment } from '../shared/schema/fields.ts';
import { KEY_TAG_BYTES, signedBytes, type Authorship } from '../shared/trust/authorship.ts';
import { fromB64url, toB64url } from '../shared/trust/bytes.ts';

const keys = new Map<string, KeyObject>();
const keyOf = (publicKey: string) => {
  let k = keys.get(publicKey);
  if (!k) {
    // An Ed25519 public key's raw 32 bytes, base64url, are its JWK `x`.
    k = createPublicKey({ key: { kty: 'OKP', crv: 'Ed25519', x: publicKey }, format: 'jwk' });
    if (keys.size > 10_000) keys.clear();
    keys.set(publicKey, k);
  }
  return k;
};

export function verifyCommentSync(id: string, c: Comment): Authorship {
  if (!c.authorKey && !c.sig) return 'unsigned';
  if (!c.authorKey || !c.sig) return 'forged';
  try {
    const raw = fromB64url(c.authorKey);
    if (raw.length !== 32) return 'forged';
    const tag = toB64url(createHash('sha256').update(raw).digest().subarray(0, KEY_TAG_BYTES));
    if (!id.startsWith(tag)) return 'forged';
    const sig = fromB64url(c.sig);
    const key = keyOf(c.authorKey);
    if (verify(null, signedBytes(id, c), key, sig)) return 'verified';
    const legacy = c.status === 'open' && c.edited === null;
    return legacy && verify(null, signedBytes(id, c, 1), key, sig) ? 'verified' : 'forged';
  } catch {
    return 'forged';
  }
}
