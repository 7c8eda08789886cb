/**
 * The limits every path that takes untrusted input applies, written once: the room id pattern
 * (store, IPC, relay path) and the size cap of one Yjs update (providers, relay, store, IPC).
 * Pure.
 */

/** A stored or relayed room: an invite's opaque id, or a local review's key (`solo-…`). */
export const ROOM_ID = /^[A-Za-z0-9_-]{1,128}$/;
/** The source of ROOM_ID without anchors, to build paths (`/relay/<room>`) from. */
export const ROOM_ID_CHARS = '[A-Za-z0-9_-]{1,128}';
/** What a room id is, for messages. */
export const ROOM_ID_RULE = '1–128 characters of A–Z a–z 0–9 _ -';

/** One Yjs update, in bytes: a scene edit is a few hundred; a whole late-join state far less. */
export const MAX_UPDATE_BYTES = 1024 * 1024;
