/**
 * Invites: a room is an opaque random id plus a random secret (y-webrtc's password: it encrypts
 * every signaling message and is never sent anywhere). Both travel only in the fragment of the
 * invite link, which browsers never send to a server. No patient identifier goes in either.
 */
export interface Invite {
  /** Opaque room id, 128 random bits, base64url. */
  room: string;
  /** Room secret, 256 random bits, base64url. */
  secret: string;
  /** Signaling server (ws:// or wss://); the relay lives at <signal>/relay. */
  signal: string;
}

/** Base64url characters for `bits` random bits. */
const charsFor = (bits: number) => Math.ceil(bits / 6);
export const MIN_SECRET_BITS = 128;
const ROOM_RE = /^[A-Za-z0-9_-]{22,64}$/;
const SECRET_RE = new RegExp(`^[A-Za-z0-9_-]{${charsFor(MIN_SECRET_BITS)},128}$`);

function randomToken(bytes: number): string {
  const b = new Uint8Array(bytes);
  globalThis.crypto.getRandomValues(b);
  let s = '';
  for (const x of b) s += String.fromCharCode(x);
  return btoa(s).replace(/\+/g, '-').replace(/\//g, '_').replace(/=+$/, '');
}

export function newInvite(signal: string): Invite {
  return { room: randomToken(16), secret: randomToken(32), signal: checkSignalUrl(signal) };
}

/** The signaling URL, checked: ws/wss only, no credentials, no query or fragment. */
export function checkSignalUrl(url: string): string {
  let u: URL;
  try {
    u = new URL(url);
  } catch {
    throw new Error(`signaling server: not a URL (${url.slice(0, 80)})`);
  }
  if (u.protocol !== 'ws:' && u.protocol !== 'wss:')
    throw new Error('signaling server: must be ws:// or wss://');
  if (u.username || u.password) throw new Error('signaling server: no credentials in the URL');
  if (u.search || u.hash) throw new Error('signaling server: no query or fragment');
  return u.href.replace(/\/$/, '');
}

/** The fragment of an invite link (without '#'). */
export function inviteFragment(i: Invite): string {
  return new URLSearchParams({ room: i.room, key: i.secret, signal: i.signal }).toString();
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
  if (!ROOM_RE.test(room)) throw new Error('invite: the room id is malformed');
  if (!SECRET_RE.test(secret))
    throw new Error(`invite: the room secret must be at least ${MIN_SECRET_BITS} random bits`);
  return { room, secret, signal: checkSignalUrl(p.get('signal') ?? '') };
}

/** The relay endpoint that goes with a signaling server. */
export const relayUrl = (signal: string) => `${signal}/relay`;
