/**
 * The study transfer's protocol: what travels between the peers of a session when one fetches
 * the study from the others (no server ever holds it). Each message is one sealed frame of its
 * own kind (trust/frames.ts) on the session's links — a WebRTC data channel per direct peer, and
 * the blind relay, which forwards ciphertext to every member (messages carry the sender's and
 * addressee's transfer tags inside the ciphertext).
 *
 *   who   (from, study)                       anyone who has this study?
 *   have  (from, to, study, serving)          I have it (and serve it, or decline to)
 *   get   (from, to, study, req, file)        send me file `file` (−1: the manifest; i: chunk i)
 *   piece (from, to, req, offset, total, b)   a piece of it, in order
 *   nack  (from, to, req, why)                I will not (declined, busy, not that file)
 *
 * Every member of the room, a viewer too, can seal a study frame, so the room's seal says nothing
 * about who sent one. A window's transfer tag is therefore the public half of an Ed25519 key of
 * its own (transferKey.ts), and every message is signed by it:
 *
 *   wire = body · Ed25519 signature (64) over "atrium/v1 transfer|" · body
 *
 * so no member can speak in another's tag (issue 33, item 6: a forged nack or piece in an honest
 * provider's tag dropped it). Messages are decoded whole and checked (tags, study ids, piece
 * bounds) before anyone acts on them; the signature is checked by the addressee only (on the
 * relay every member sees every message). Pure.
 */
import * as decoding from 'lib0/decoding';
import * as encoding from 'lib0/encoding';
import type { Bytes } from '../trust/bytes.ts';
import { STUDY_MESSAGE } from '../trust/frames.ts';
import { STUDY_ID, type StudyIdentity } from './identity.ts';
import type { Manifest } from './schema.ts';

/** One way to the session's other peers. */
export interface TransferLink {
  /** Stable for the connection (`rtc:<peer>` or `relay`). */
  readonly id: string;
  /** Seal and hand over one message; resolves once the transport has it. */
  send(message: Uint8Array): Promise<void>;
  /** Bytes the transport has queued and not yet sent. */
  buffered(): number;
  /** Bytes per second this link may carry for the study (the relay's per-member rate), or Infinity. */
  readonly rate: number;
  /** The relay reaches every member: a message on it is seen by all, used by its addressee. */
  readonly broadcast: boolean;
}

/** What a peer serves: the package it has open. */
export interface ServedStudy {
  identity: StudyIdentity;
  /** File names by index: chunks in manifest order. */
  files: readonly string[];
  /** A file's stored bytes (the manifest, or a chunk's gzip, checked against the manifest). */
  read(path: string): Promise<Uint8Array>;
}

export const PIECE_BYTES = 60 * 1024;
/** A link is not given another piece while it has this much queued. */
export const HIGH_WATER_BYTES = 256 * 1024;
/**
 * A transfer tag: a raw 32-byte Ed25519 public key in canonical base64url (43 characters, the
 * last one's two spare bits zero, so one key has one tag).
 */
export const TRANSFER_TAG = /^[A-Za-z0-9_-]{42}[AEIMQUYcgkosw048]$/;
export const TRANSFER_SIGNATURE_BYTES = 64;
/** What a transfer signature is over: this label, then the message's body. */
export const TRANSFER_SIGN_LABEL = 'atrium/v1 transfer|';
const MAX_WHY = 200;
/** No package file is larger than this (a 2048³ chunk would not fit the GPU either). */
const MAX_FILE_BYTES = 1024 * 1024 * 1024;
const OP = { who: 0, have: 1, get: 2, piece: 3, nack: 4 } as const;

export type TransferMessage =
  | { op: 'who'; from: string; study: string }
  | { op: 'have'; from: string; to: string; study: string; serving: boolean }
  | { op: 'get'; from: string; to: string; study: string; req: number; file: number }
  | {
      op: 'piece';
      from: string;
      to: string;
      req: number;
      offset: number;
      total: number;
      bytes: Uint8Array;
    }
  | { op: 'nack'; from: string; to: string; req: number; why: string };

/** A message as it leaves a window: `from` is the window's own tag, filled in when it is signed. */
export type UnsentTransfer = TransferMessage extends infer T
  ? T extends TransferMessage
    ? Omit<T, 'from'>
    : never
  : never;

/** A message off the wire: decoded and checked, its signature not yet verified. */
export interface ReceivedTransfer {
  m: TransferMessage;
  /** The signed bytes (the message without its signature). */
  body: Bytes;
  signature: Bytes;
}

/** The message's body: what its sender signs (transferKey.ts `signTransfer` adds the signature). */
export function encodeTransfer(m: TransferMessage): Uint8Array {
  const e = encoding.createEncoder();
  encoding.writeVarUint(e, STUDY_MESSAGE);
  encoding.writeVarUint(e, OP[m.op]);
  encoding.writeVarString(e, m.from);
  if (m.op !== 'who') encoding.writeVarString(e, m.to);
  if (m.op === 'who' || m.op === 'have' || m.op === 'get') encoding.writeVarString(e, m.study);
  if (m.op === 'have') encoding.writeUint8(e, m.serving ? 1 : 0);
  if (m.op === 'get' || m.op === 'piece' || m.op === 'nack') encoding.writeVarUint(e, m.req);
  if (m.op === 'get') encoding.writeVarInt(e, m.file);
  if (m.op === 'piece') {
    encoding.writeVarUint(e, m.offset);
    encoding.writeVarUint(e, m.total);
    encoding.writeVarUint8Array(e, m.bytes);
  }
  if (m.op === 'nack') encoding.writeVarString(e, m.why);
  return encoding.toUint8Array(e);
}

/**
 * Decode and check one message off the wire (body · signature); throws with what is wrong (the
 * caller counts and drops it). The signature is only split off: transferKey.ts verifies it.
 */
export function decodeTransfer(wire: Uint8Array): ReceivedTransfer {
  if (wire.length <= TRANSFER_SIGNATURE_BYTES) throw new Error('truncated study message');
  const body = wire.slice(0, wire.length - TRANSFER_SIGNATURE_BYTES) as Bytes;
  const signature = wire.slice(wire.length - TRANSFER_SIGNATURE_BYTES) as Bytes;
  return { m: decodeBody(body), body, signature };
}

function decodeBody(message: Uint8Array): TransferMessage {
  const d = decoding.createDecoder(message);
  if (decoding.readVarUint(d) !== STUDY_MESSAGE) throw new Error('not a study message');
  const op = decoding.readVarUint(d);
  const tag = () => {
    const t = decoding.readVarString(d);
    if (!TRANSFER_TAG.test(t)) throw new Error('bad transfer tag');
    return t;
  };
  const study = () => {
    const s = decoding.readVarString(d);
    if (!STUDY_ID.test(s)) throw new Error('bad study id');
    return s;
  };
  const from = tag();
  let m: TransferMessage;
  if (op === OP.who) m = { op: 'who', from, study: study() };
  else {
    const to = tag();
    if (op === OP.have)
      m = { op: 'have', from, to, study: study(), serving: decoding.readUint8(d) === 1 };
    else if (op === OP.get) {
      const s = study();
      const req = decoding.readVarUint(d);
      m = { op: 'get', from, to, study: s, req, file: decoding.readVarInt(d) };
    } else if (op === OP.piece) {
      const req = decoding.readVarUint(d);
      const offset = decoding.readVarUint(d);
      const total = decoding.readVarUint(d);
      const bytes = decoding.readVarUint8Array(d);
      if (total > MAX_FILE_BYTES || bytes.length > PIECE_BYTES || offset + bytes.length > total)
        throw new Error('piece out of range');
      m = { op: 'piece', from, to, req, offset, total, bytes };
    } else if (op === OP.nack) {
      const req = decoding.readVarUint(d);
      m = { op: 'nack', from, to, req, why: decoding.readVarString(d).slice(0, MAX_WHY) };
    } else throw new Error(`unknown study message ${op}`);
  }
  if (d.pos !== message.length) throw new Error('trailing bytes');
  return m;
}

/** Sends messages signed in this window's tag (transferKey.ts `createSpeaker`). */
export interface TransferSpeaker {
  /** Sign and send; rejects when the link does. */
  send(link: TransferLink, m: UnsentTransfer): Promise<void>;
  /** Sign and send; a closed link is not an error (the transfer notices by itself). */
  say(link: TransferLink, m: UnsentTransfer): Promise<void>;
}

export interface TransferStatus {
  state: 'idle' | 'looking' | 'fetching' | 'done' | 'refused';
  study: StudyIdentity | null;
  bytesDone: number;
  bytesTotal: number;
  filesDone: number;
  files: number;
  /** Peers serving this transfer now. */
  peers: number;
  /** Peers that have the study and decline to serve it. */
  declined: number;
  /** Peers dropped for this transfer, and why (wrong bytes, stalled, claimed it, …). */
  dropped: { peer: string; why: string }[];
  /** Files whose bytes did not match the manifest (refused, fetched again). */
  refusedFiles: number;
  /** Bytes served to peers by this window. */
  servedBytes: number;
  /** Study messages refused as malformed. */
  malformed: number;
  /**
   * Study messages to this window refused because their signature does not verify for the tag
   * they claim (another member speaking in a peer's tag): ignored, nobody blamed.
   */
  forged: number;
  startedAt: number | null;
  firstFileAt: number | null;
  doneAt: number | null;
  bytesPerSecond: number;
  etaSeconds: number | null;
  error: string | null;
}

/** What a window fetching a study gives the transfer. */
export interface FetchOptions {
  want: StudyIdentity;
  /** The most this window may store: a larger study is refused before anything is fetched. */
  budgetBytes: number;
  /** A file kept from an earlier (partial) fetch, or null. */
  kept(path: string): Promise<Uint8Array | null>;
  /** Keep a verified file (the local library). */
  keep(path: string, bytes: Uint8Array): Promise<void>;
}

export interface StudyFetch {
  /** The manifest, verified against the study id (rejects when refused). */
  manifest: Promise<{ bytes: Uint8Array; manifest: Manifest }>;
  /** A package file, verified; asked-for files jump the queue. */
  read(path: string): Promise<Uint8Array>;
  /** Every file verified and kept. */
  done: Promise<void>;
}
