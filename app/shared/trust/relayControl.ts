/**
 * The relay's only words to its members: control frames, told from sealed frames by their first
 * byte (0; sealed frames start with FRAME_VERSION). `[0, CONTROL_MEMBERS, n & 0xff, n >> 8]` is
 * the room's member count, sent on every join and leave and as a keepalive;
 * `[0, CONTROL_LOG, n (u32 LE)]` the number of document frames in the room's stream (a relay on
 * Redis, after a joiner's catch-up): an editor told a long one compacts it. Not sealed: they
 * carry nothing else, and a client only counts them. The one control frame a member sends is
 * `[0, CONTROL_SNAPSHOT, sealed frame]`: its document as one sealed, signed update, which the
 * relay keeps in place of the stream behind it.
 */
export const CONTROL_VERSION_BYTE = 0;
export const CONTROL_MEMBERS = 1;
export const CONTROL_LOG = 2;
export const CONTROL_SNAPSHOT = 3;

export const logFrame = (n: number): Uint8Array => {
  const b = new Uint8Array(6);
  b[0] = CONTROL_VERSION_BYTE;
  b[1] = CONTROL_LOG;
  new DataView(b.buffer).setUint32(2, Math.min(n, 0xffffffff), true);
  return b;
};
export const snapshotFrame = (sealed: Uint8Array): Uint8Array => {
  const b = new Uint8Array(sealed.length + 2);
  b[0] = CONTROL_VERSION_BYTE;
  b[1] = CONTROL_SNAPSHOT;
  b.set(sealed, 2);
  return b;
};

export const membersFrame = (n: number): Uint8Array =>
  Uint8Array.of(CONTROL_VERSION_BYTE, CONTROL_MEMBERS, n & 0xff, (n >> 8) & 0xff);
