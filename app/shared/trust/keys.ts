/**
 * The keys of a shared session, all through WebCrypto (the page's, Node's in main and tests; no
 * hand-written crypto):
 *
 * - the **read key** (the invite's 256-bit secret): HKDF-SHA256 derives from it one AES-GCM-256
 *   key per frame kind and the relay room's name, each under its own label, salted with the room
 *   id. Whoever holds a link (editor or viewer) has it.
 * - the **write key**: an Ed25519 key pair made when the session starts. Editor links carry its
 *   32-byte seed, viewer links only its public key; every document update is signed with it.
 * - a user's **identity key** (see identity.ts) signs their comments; it never leaves the device.
 */
import { concat, fromB64url, toB64url, utf8, type Bytes } from './bytes.ts';
import { relayRoomName } from './relayControl.ts';

type Key = Awaited<ReturnType<typeof globalThis.crypto.subtle.importKey>>;
const subtle = () => globalThis.crypto.subtle;

/** The frame kinds, each sealed under its own key (and named in the associated data). */
export const FRAME_KINDS = {
  /** y-protocols sync step 1: a state vector (asks for what the sender lacks). */
  syncRequest: 1,
  /** sync step 2 or an update: document content, which must carry the write key's signature. */
  syncUpdate: 2,
  /** Awareness (presence, pointer, camera, the session clock). */
  awareness: 3,
  /** Awareness query. */
  queryAwareness: 4,
  /**
   * The study package travelling between peers (app/shared/study/peerTransfer.ts): never
   * signed by the write key — each message is signed by its sender window's own transfer key
   * (study/transferKey.ts), and every byte is checked against the manifest's sha256, which the
   * invite names.
   */
  study: 5,
  /**
   * A viewer's presence in a large session (past the relay's small room): sealed under its own
   * key, so that the other viewers drop it unopened by its kind byte — only editors open it (the
   * presenter answers clock pings from it). O(n) frames opened per renewal wave, not O(n²).
   */
  audience: 6,
} as const;
export type FrameKind = (typeof FRAME_KINDS)[keyof typeof FRAME_KINDS];
const KIND_VALUES = Object.values(FRAME_KINDS) as FrameKind[];
export const isFrameKind = (k: number): k is FrameKind => (KIND_VALUES as number[]).includes(k);

export interface RoomKeys {
  room: string;
  /**
   * The relay room's name: derived from the read key (so the room id alone does not reach the
   * relay), then the write public key (relayControl.ts `relayRoomName`).
   */
  relayRoom: string;
  /** One AES-GCM key per frame kind. */
  seal: Map<FrameKind, Key>;
  /** The write key's public half (verifies document updates) and, for editors, its private half. */
  verify: Key;
  sign: Key | null;
  canWrite: boolean;
}

/** PKCS#8 wrapping of a raw 32-byte Ed25519 seed (RFC 8410): WebCrypto imports seeds only so. */
const PKCS8_ED25519 = Uint8Array.from([
  0x30, 0x2e, 0x02, 0x01, 0x00, 0x30, 0x05, 0x06, 0x03, 0x2b, 0x65, 0x70, 0x04, 0x22, 0x04, 0x20,
]);

/** Import an Ed25519 private key from its seed, and its public key (raw, 32 bytes). */
export async function ed25519FromSeed(seed: Uint8Array): Promise<{ sign: Key; publicRaw: Bytes }> {
  if (seed.length !== 32) throw new Error('write key: the seed must be 32 bytes');
  const extractable = await subtle().importKey(
    'pkcs8',
    concat(PKCS8_ED25519, seed),
    { name: 'Ed25519' },
    true,
    ['sign'],
  );
  const jwk = await subtle().exportKey('jwk', extractable);
  const sign = await subtle().importKey(
    'pkcs8',
    concat(PKCS8_ED25519, seed),
    { name: 'Ed25519' },
    false,
    ['sign'],
  );
  return { sign, publicRaw: fromB64url(jwk.x!) };
}

export const importVerifyKey = (publicRaw: Bytes): Promise<Key> => {
  if (publicRaw.length !== 32) throw new Error('write key: the public key must be 32 bytes');
  return subtle().importKey('raw', publicRaw, { name: 'Ed25519' }, true, ['verify']);
};

export async function signBytes(key: Key, data: Bytes): Promise<Bytes> {
  return new Uint8Array(await subtle().sign('Ed25519', key, data));
}

export async function verifyBytes(key: Key, sig: Bytes, data: Bytes): Promise<boolean> {
  if (sig.length !== 64) return false;
  try {
    return await subtle().verify('Ed25519', key, sig, data);
  } catch {
    return false;
  }
}

/** HKDF-SHA256 from the read key, one label per use; salted with the room id. */
async function hkdfBits(secret: Key, room: string, label: string, bits: number) {
  return new Uint8Array(
    await subtle().deriveBits(
      { name: 'HKDF', hash: 'SHA-256', salt: utf8(`atrium/v1 room ${room}`), info: utf8(label) },
      secret,
      bits,
    ),
  );
}

/**
 * Every key of a room from an invite's fields. `writeSeed` is null for a viewer link. Throws
 * when the seed does not match the link's public key (a link stitched from two sessions).
 */
export async function deriveRoomKeys(opts: {
  room: string;
  secret: string;
  writePublic: string;
  writeSeed: string | null;
}): Promise<RoomKeys> {
  const secretBytes = fromB64url(opts.secret);
  if (secretBytes.length < 16) throw new Error('read key: at least 128 bits');
  const master = await subtle().importKey('raw', secretBytes, 'HKDF', false, ['deriveBits']);
  const seal = new Map<FrameKind, Key>();
  for (const kind of KIND_VALUES) {
    const raw = await hkdfBits(master, opts.room, `atrium/v1 seal ${kind}`, 256);
    seal.set(kind, await subtle().importKey('raw', raw, 'AES-GCM', false, ['encrypt', 'decrypt']));
  }
  const publicRaw = fromB64url(opts.writePublic);
  // The relay room carries the write public key, so the relay can check who compacts it.
  const relayRoom = relayRoomName(
    toB64url(await hkdfBits(master, opts.room, 'atrium/v1 relay room', 128)),
    publicRaw,
  );
  const verify = await importVerifyKey(publicRaw);
  let sign: Key | null = null;
  if (opts.writeSeed) {
    const w = await ed25519FromSeed(fromB64url(opts.writeSeed));
    if (toB64url(w.publicRaw) !== toB64url(publicRaw))
      throw new Error('invite: the write key does not belong to this session');
    sign = w.sign;
  }
  return { room: opts.room, relayRoom, seal, verify, sign, canWrite: sign !== null };
}

/** A short, readable fingerprint of a public key (SHA-256, first 8 bytes, hex in groups). */
export async function fingerprint(publicRaw: Bytes): Promise<string> {
  const h = new Uint8Array(await subtle().digest('SHA-256', publicRaw));
  const hex = [...h.slice(0, 8)].map((b) => b.toString(16).padStart(2, '0')).join('');
  return hex.match(/.{4}/g)!.join(' ');
}
