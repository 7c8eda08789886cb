/**
 * Invites. A room is an opaque random id plus keys that travel only in the fragment of the
 * invite link, which browsers never send to a server. No patient identifier goes in any of it.
 *
 * - `key`: the read key, 256 random bits: every frame of the session is sealed under keys
 *   derived from it (app/shared/trust), and y-webrtc's signaling messages are encrypted with it.
 * - `pub`: the session's write key, public half (Ed25519, 32 bytes): every peer verifies each
 *   document update against it.
 * - `write`: the write key's 32-byte seed, in **editor** links only. A **viewer** link is the
 *   same link without it: it reads and shares presence, and can never write.
 * - `study`: the study package the session reviews — the sha256 of its manifest and its size
 *   (app/shared/study/identity.ts). A joiner without it fetches it from the peers and checks
 *   every byte against this; a window with another study open does not join.
 */
import { parseStudyRef, studyRef, type StudyIdentity } from '../study/identity.ts';
import { fromB64url, randomBytes, toB64url } from '../trust/bytes.ts';
import { deriveRoomKeys, ed25519FromSeed, type RoomKeys } from '../trust/keys.ts';

export interface Invite {
  /** Opaque room id, 128 random bits, base64url (y-webrtc's signaling topic). */
  room: string;
  /** Read key, 256 random bits, base64url. */
  secret: string;
  /** Signaling server (wss://, or ws:// on loopback); the relay lives at <signal>/relay. */
  signal: string;
  /** The write key's public half, base64url. */
  pub: string;
  /** The write key's seed (editor links), or null (viewer links). */
  write: string | null;
  /** The study the session reviews (null: a link from before studies were named). */
  study: StudyIdentity | null;
  /**
   * Further signaling servers whose relays serve the same rooms (processes sharing one Redis):
   * the relay fails over to them, in order, when one dies. Absent or empty: `signal` only.
   */
  relays?: string[];
}

/** At most this many further relays in an invite. */
export const MAX_RELAYS = 8;

export type Role = 'editor' | 'viewer';
export const roleOf = (i: Invite): Role => (i.write ? 'editor' : 'viewer');

/** Base64url characters for `bits` random bits. */
const charsFor = (bits: number) => Math.ceil(bits / 6);
export const MIN_SECRET_BITS = 128;
const ROOM_RE = /^[A-Za-z0-9_-]{22,64}$/;
const SECRET_RE = new RegExp(`^[A-Za-z0-9_-]{${charsFor(MIN_SECRET_BITS)},128}$`);
const KEY32_RE = /^[A-Za-z0-9_-]{43}$/;

/** A new session about `study`: fresh room id, read key and write key pair. The editor's invite. */
export async function newInvite(
  signal: string,
  study: StudyIdentity | null = null,
  relays: string[] = [],
): Promise<Invite> {
  if (relays.length > MAX_RELAYS) throw new Error(`at most ${MAX_RELAYS} further relays`);
  const seed = randomBytes(32);
  const { publicRaw } = await ed25519FromSeed(seed);
  return {
    room: toB64url(randomBytes(16)),
    secret: toB64url(randomBytes(32)),
    signal: checkSignalUrl(signal),
    pub: toB64url(publicRaw),
    write: toB64url(seed),
    study,
    ...(relays.length ? { relays: relays.map(checkSignalUrl) } : {}),
  };
}

/** The viewer link of a session: the same, without the write key. */
export const viewerInvite = (i: Invite): Invite => ({ ...i, write: null });

const LOOPBACK = /^(localhost|127(\.\d{1,3}){3}|\[::1\])$/;

/**
 * The signaling URL, checked: wss://, or ws:// to a loopback host only (a remote server over
 * plain ws:// would put the room id and the traffic's shape on the wire); no credentials, no
 * query or fragment.
 */
export function checkSignalUrl(url: string): string {
  let u: URL;
  try {
    u = new URL(url);
  } catch {
    throw new Error(`signaling server: not a URL (${url.slice(0, 80)})`);
  }
  if (u.protocol !== 'ws:' && u.protocol !== 'wss:')
    throw new Error('signaling server: must be ws:// or wss://');
  if (u.protocol === 'ws:' && !LOOPBACK.test(u.hostname))
    throw new Error('signaling server: a remote server must be wss:// (ws:// only on loopback)');
  if (u.username || u.password) throw new Error('signaling server: no credentials in the URL');
  if (u.search || u.hash) throw new Error('signaling server: no query or fragment');
  return u.href.replace(/\/$/, '');
}

/** The fragment of an invite link (without '#'). */
export function inviteFragment(i: Invite): string {
  const p = new URLSearchParams({ room: i.room, key: i.secret, pub: i.pub });
  if (i.write) p.set('write', i.write);
  if (i.study) p.set('study', studyRef(i.study));
  p.set('signal', i.signal);
  for (const r of i.relays ?? []) p.append('relay', r);
  return p.toString();
}

/**
 * Parse an invite fragment. Returns null when the fragment holds no invite; throws with the
 * field named when it holds a broken one.
 */
export function parseInvite(fragment: string): Invite | null {
  const p = new URLSearchParams(fragment.replace(/^#/, ''));
  if (!p.has('room') && !p.has('key')) return null;
  const room = p.get('room') ?? '';
  const secret = p.get('key') ?? '';
  const pub = p.get('pub') ?? '';
  const write = p.get('write');
  if (!ROOM_RE.test(room)) throw new Error('invite: the room id is malformed');
  if (!SECRET_RE.test(secret))
    throw new Error(`invite: the room secret must be at least ${MIN_SECRET_BITS} random bits`);
  if (!KEY32_RE.test(pub))
    throw new Error('invite: the session’s write key is missing (a link from an older version?)');
  if (write !== null && !KEY32_RE.test(write))
    throw new Error('invite: the write key is malformed');
  fromB64url(pub);
  let study: StudyIdentity | null = null;
  const ref = p.get('study');
  if (ref !== null) {
    try {
      study = parseStudyRef(ref);
    } catch (e) {
      throw new Error(`invite: ${(e as Error).message}`);
    }
  }
  const relays = p.getAll('relay');
  if (relays.length > MAX_RELAYS)
    throw new Error(`invite: ${relays.length} relays, at most ${MAX_RELAYS}`);
  return {
    room,
    secret,
    pub,
    write,
    study,
    signal: checkSignalUrl(p.get('signal') ?? ''),
    ...(relays.length ? { relays: relays.map((r) => checkSignalUrl(r)) } : {}),
  };
}

/** Every key of the invite's room (async: WebCrypto). */
export const inviteKeys = (i: Invite): Promise<RoomKeys> =>
  deriveRoomKeys({ room: i.room, secret: i.secret, writePublic: i.pub, writeSeed: i.write });

/** The relay endpoint that goes with a signaling server. */
export const relayUrl = (signal: string) => `${signal}/relay`;

/** The relays an invite names: its signaling server's first, then the others it lists. */
export const relayEndpoints = (i: Invite): { url: string; fallbacks: string[] } => ({
  url: relayUrl(i.signal),
  fallbacks: (i.relays ?? []).map(relayUrl),
});
