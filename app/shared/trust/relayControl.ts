/**
 * The relay's only words to its members: control frames, told from sealed frames by their first
 * byte (0; sealed frames start with FRAME_VERSION). `[0, CONTROL_MEMBERS, n & 0xff, n >> 8]` is
 * the room's member count, sent on every join and leave and as a keepalive. Not sealed: it
 * carries nothing else, and a client only counts it.
 */
export const CONTROL_VERSION_BYTE = 0;
export const CONTROL_MEMBERS = 1;

export const membersFrame = (n: number): Uint8Array =>
  Uint8Array.of(CONTROL_VERSION_BYTE, CONTROL_MEMBERS, n & 0xff, (n >> 8) & 0xff);
