/**
 * The relay's control frames, told from sealed frames by their first byte (0; sealed frames
 * start with FRAME_VERSION). Not sealed: each carries nothing but what is written here.
 *
 * The relay to its members:
 *   `[0, CONTROL_MEMBERS, n & 0xff, n >> 8]`  the room's member count (join, leave, keepalive);
 *   `[0, CONTROL_LOG, n (u32 LE)]`            the document frames in the room's stream (a relay on
 *                                              Redis, after a joiner's catch-up): an editor told of
 *                                              a long one compacts it.
 * A member to the relay:
 *   `[0, CONTROL_SNAPSHOT, sealed frame]`     an older build's snapshot: kept as a stream entry,
 *                                              never trusted to trim (anyone with the read key
 *                                              can make one);
 *   `[0, CONTROL_SIGNED_SNAPSHOT, t (u64 LE ms), signature (64), sealed frame]`  the member's
 *                                              document as one sealed, signed update, and the
 *                                              write key's signature over the relay room, t and
 *                                              the frame (`snapshotSignedBytes`): the relay checks
 *                                              it against the writer its room name carries, so
 *                                              only an editor compacts, and never behind an older
 *                                              snapshot (level 2);
 *   `[0, CONTROL_AUDIENCE, 0|1]`              whether this member takes audience presence (a
 *                                              viewer in a large room does not: the relay keeps
 *                                              the other viewers' renewals from it, so a renewal
 *                                              wave is O(n) deliveries, not O(n²)) (level 2);
 *   `[0, CONTROL_SIGNED_UPDATE, signature (64), sealed frame]`  one document frame (kind
 *                                              syncUpdate) and the write key's signature over the
 *                                              relay room and the frame but its trailer
 *                                              (`updatePayload`; the trailer, the members'
 *                                              signature, is made at the same time): the
 *                                              relay checks it as it checks a snapshot and passes
 *                                              on the frame alone (level 3). The frame's own
 *                                              signature is over the room id, which the relay
 *                                              never learns; this one lets it refuse a document
 *                                              frame that no editor made before it reaches anyone
 *                                              or the room's stream. At level 3 an editor sends
 *                                              every document frame so, and a bare one closes its
 *                                              sender.
 *
 * The relay room's name is the read key's derived name followed by the session's write public
 * key (`relayRoomName`): the relay learns the one key it may check snapshots by from the name
 * its members meet under, which only holders of the read key can compute.
 */
import { concat, fromB64url, toB64url, utf8 } from './bytes.ts';

export const CONTROL_VERSION_BYTE = 0;
export const CONTROL_MEMBERS = 1;
export const CONTROL_LOG = 2;
export const CONTROL_SNAPSHOT = 3;
export const CONTROL_SIGNED_SNAPSHOT = 4;
export const CONTROL_AUDIENCE = 5;
export const CONTROL_SIGNED_UPDATE = 6;
/** The relay levels: signed snapshots and the audience filter (2); signed document frames (3). */
export const RELAY_LEVEL_SNAPSHOTS = 2;
export const RELAY_LEVEL_SIGNED_UPDATES = 3;
/** The subprotocols a member of this build asks for, the older relays' first (see above). */
export const RELAY_PROTOCOLS = [
  'atrium-relay',
  `atrium-relay.${RELAY_LEVEL_SNAPSHOTS}`,
  `atrium-relay.${RELAY_LEVEL_SIGNED_UPDATES}`,
] as const;
/** The relay level a handshake agreed on (0: a relay of the first build, or none). */
export const relayLevelOf = (protocol: string): number =>
  protocol === RELAY_PROTOCOLS[2]
    ? RELAY_LEVEL_SIGNED_UPDATES
    : protocol === RELAY_PROTOCOLS[1]
      ? RELAY_LEVEL_SNAPSHOTS
      : 0;
/** The relay's choice among the subprotocols a client asked for: the highest (false: none). */
export function chooseRelayProtocol(asked: Set<string>): string | false {
  for (const p of [...RELAY_PROTOCOLS].reverse()) if (asked.has(p)) return p;
  return false;
}
/** Bytes before the sealed frame in a signed snapshot: control (2), time (8), signature (64). */
export const SIGNED_SNAPSHOT_HEAD = 2 + 8 + 64;
/** Bytes before the sealed frame in a signed document frame: control (2), signature (64). */
export const SIGNED_UPDATE_HEAD = 2 + 64;

/** Characters of the read key's part of a relay room name (128 bits), and of the writer's. */
const BASE_CHARS = 22;
const WRITER_CHARS = 43;

export const relayRoomName = (base: string, writePublicRaw: Uint8Array): string =>
  `${base}${toB64url(writePublicRaw)}`;

/** The write public key a relay room's name carries, or null (a name of an older build). */
export function writerOf(relayRoom: string): Uint8Array | null {
  if (relayRoom.length !== BASE_CHARS + WRITER_CHARS) return null;
  try {
    const raw = fromB64url(relayRoom.slice(BASE_CHARS));
    return raw.length === 32 ? raw : null;
  } catch {
    return null;
  }
}

/** What the write key signs for the relay: the room, the snapshot's time (8 bytes) and frame. */
export const snapshotPayload = (relayRoom: string, time: Uint8Array, sealed: Uint8Array) =>
  concat(utf8(`atrium/v1 relay snapshot|${relayRoom}|`), time, sealed);

/** A snapshot made at `t` (ms): its time bytes and what the write key signs. */
export const snapshotSignedBytes = (relayRoom: string, t: number, sealed: Uint8Array) => {
  const time = new Uint8Array(8);
  new DataView(time.buffer).setBigUint64(0, BigInt(Math.max(0, Math.floor(t))), true);
  return { time, bytes: snapshotPayload(relayRoom, time, sealed) };
};

/**
 * What the write key signs for the relay beside a document frame: the relay room and the frame's
 * version, kind, nonce and ciphertext (all but its trailer).
 */
export const updatePayload = (relayRoom: string, body: Uint8Array) =>
  concat(utf8(`atrium/v1 relay update|${relayRoom}|`), body);

export const signedUpdateFrame = (signature: Uint8Array, sealed: Uint8Array) =>
  concat(Uint8Array.of(CONTROL_VERSION_BYTE, CONTROL_SIGNED_UPDATE), signature, sealed);

/** A signed document frame's parts, or null when it is too short to be one. */
export function parseSignedUpdate(
  b: Uint8Array,
): { signature: Uint8Array; sealed: Uint8Array } | null {
  if (b.length <= SIGNED_UPDATE_HEAD || b[1] !== CONTROL_SIGNED_UPDATE) return null;
  return { signature: b.subarray(2, SIGNED_UPDATE_HEAD), sealed: b.subarray(SIGNED_UPDATE_HEAD) };
}

export const logFrame = (n: number): Uint8Array => {
  const b = new Uint8Array(6);
  b[0] = CONTROL_VERSION_BYTE;
  b[1] = CONTROL_LOG;
  new DataView(b.buffer).setUint32(2, Math.min(n, 0xffffffff), true);
  return b;
};

/** An older build's snapshot frame (sent to a relay that did not say its level). */
export const snapshotFrame = (sealed: Uint8Array): Uint8Array =>
  concat(Uint8Array.of(CONTROL_VERSION_BYTE, CONTROL_SNAPSHOT), sealed);

export const signedSnapshotFrame = (time: Uint8Array, signature: Uint8Array, sealed: Uint8Array) =>
  concat(Uint8Array.of(CONTROL_VERSION_BYTE, CONTROL_SIGNED_SNAPSHOT), time, signature, sealed);

/** A signed snapshot's parts, or null when it is too short to be one. */
export function parseSignedSnapshot(
  b: Uint8Array,
): { t: number; time: Uint8Array; signature: Uint8Array; sealed: Uint8Array } | null {
  if (b.length <= SIGNED_SNAPSHOT_HEAD || b[1] !== CONTROL_SIGNED_SNAPSHOT) return null;
  const time = b.subarray(2, 10);
  const t = Number(new DataView(b.buffer, b.byteOffset + 2, 8).getBigUint64(0, true));
  return {
    t,
    time,
    signature: b.subarray(10, SIGNED_SNAPSHOT_HEAD),
    sealed: b.subarray(SIGNED_SNAPSHOT_HEAD),
  };
}

export const membersFrame = (n: number): Uint8Array =>
  Uint8Array.of(CONTROL_VERSION_BYTE, CONTROL_MEMBERS, n & 0xff, (n >> 8) & 0xff);
export const audienceFrame = (takes: boolean): Uint8Array =>
  Uint8Array.of(CONTROL_VERSION_BYTE, CONTROL_AUDIENCE, takes ? 1 : 0);
