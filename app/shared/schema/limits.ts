/**
 * The limits every path that takes untrusted input applies, written once: the room id pattern
 * (store, IPC, relay path), the size cap of one Yjs update (providers, relay, store, IPC), the
 * relay's rates and a study's phase count (the manifest's check, a phase index's field). Pure.
 */

/** A stored or relayed room: an invite's opaque id, or a local review's key (`solo-…`). */
export const ROOM_ID = /^[A-Za-z0-9_-]{1,128}$/;
/** The source of ROOM_ID without anchors, to build paths (`/relay/<room>`) from. */
export const ROOM_ID_CHARS = '[A-Za-z0-9_-]{1,128}';
/** What a room id is, for messages. */
export const ROOM_ID_RULE = '1–128 characters of A–Z a–z 0–9 _ -';

/** One Yjs update, in bytes: a scene edit is a few hundred; a whole late-join state far less. */
export const MAX_UPDATE_BYTES = 1024 * 1024;

/** The relay's sustained byte rate per member (its token bucket). */
export const RELAY_BYTES_PER_SECOND = 2 * 1024 * 1024;
/** What the study transfer sends through the relay per member: under the relay's rate, so the
 * session's own messages keep their share and the relay never drops the sender. */
export const RELAY_STUDY_BYTES_PER_SECOND = Math.floor(RELAY_BYTES_PER_SECOND * 0.7);

/** A study's phases at most (the manifest's check; a phase index's range, schema/fields.ts). */
export const MAX_PHASES = 256;
