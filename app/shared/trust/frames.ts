/**
 * Sealed frames: every message a peer sends — document sync and updates, awareness (with the
 * session clock), awareness queries — leaves it as one sealed frame, on every path (a WebRTC
 * data channel, on top of DTLS; the relay, which is what keeps the server blind).
 *
 *   frame     = version (1) · kind (1) · nonce (12, fresh random) · AES-GCM-256 ciphertext
 *               · trailer (64)
 *   AD        = "atrium/v1 frame|<room>|<kind>"  (a frame cannot be moved to another room/kind)
 *   plaintext = flags (1) · the y-protocols message
 *   trailer   = Ed25519 signature by the write key over "atrium/v1 sign|<room>|<kind>|" · nonce ·
 *               ciphertext when the flags say SIGNED, else 64 random bytes (every frame looks
 *               alike, so the relay cannot tell an editor's from a viewer's)
 *
 * Encrypt-then-sign: the signature covers the ciphertext, so it confirms no guess about the
 * plaintext to whoever sees the frame, and a receiver verifies and decrypts at once.
 *
 * Policy, in `open`: a frame that does not decrypt is refused; a document update (sync step 2 or
 * update) must carry a valid signature by the session's write key, else it is refused, counted
 * and never applied. Presence (`presencePolicy`): an editor signs every presence frame it sends;
 * one that is not signed by the write key (a viewer's) steers no one — each state in it loses
 * its device drag, its presenting, its editor role and its clock's authority (it may ping, so
 * its own view syncs, but it cannot be elected the session's time reference nor answer others'
 * pings), a state for a client id an editor's signed presence holds is dropped, and past
 * `maxUnsignedClients` new client ids are dropped; no frame, signed or not, may carry a state
 * for this window's own client id (y-protocols would take it as this window's). A viewer's
 * `seal` refuses to send document updates at all.
 *
 * Replaying a frame inside its room is harmless: Yjs updates are idempotent and awareness
 * ignores older clocks.
 *
 * The trailer is signed over the room id, which the relay never learns. For a relay that checks
 * document frames (relayControl.ts, level 3) `sealForRelay` adds a second signature by the write
 * key, over the relay room and the frame but its trailer, made alongside the first; the relay
 * checks it and passes on the frame alone, so members never see (nor can replay) it.
 */
import * as decoding from 'lib0/decoding';
import * as encoding from 'lib0/encoding';
import { concat, randomBytes, utf8, type Bytes } from './bytes.ts';
import { signedUpdateFrame, updatePayload } from './relayControl.ts';
import {
  FRAME_KINDS,
  isFrameKind,
  signBytes,
  verifyBytes,
  type FrameKind,
  type RoomKeys,
} from './keys.ts';

export const FRAME_VERSION = 1;
export const SIGNATURE_BYTES = 64;
/** Bytes a frame adds to its message: header, nonce, GCM tag, flags, trailer. */
export const FRAME_OVERHEAD = 2 + 12 + 16 + 1 + SIGNATURE_BYTES;
const SIGNED = 1;
const HELLO = 2;

/** The y-protocols message types. */
const SYNC = 0,
  AWARENESS = 1,
  QUERY_AWARENESS = 3;
/** This app's own message type, beside y-protocols': the study transfer (peerTransfer.ts). */
export const STUDY_MESSAGE = 100;

/** The frame kind of a y-protocols message, or null when it is none this app sends. */
export function kindOf(message: Uint8Array): FrameKind | null {
  try {
    const d = decoding.createDecoder(message);
    const type = decoding.readVarUint(d);
    if (type === SYNC) {
      const step = decoding.readVarUint(d);
      if (step === 0) return FRAME_KINDS.syncRequest;
      if (step === 1 || step === 2) return FRAME_KINDS.syncUpdate;
      return null;
    }
    if (type === AWARENESS) return FRAME_KINDS.awareness;
    if (type === QUERY_AWARENESS) return FRAME_KINDS.queryAwareness;
    if (type === STUDY_MESSAGE) return FRAME_KINDS.study;
    return null;
  } catch {
    return null;
  }
}

export type Opened =
  | { ok: true; kind: FrameKind; message: Uint8Array; signed: boolean; hello: boolean }
  | { ok: false; error: string };

export interface FrameCodec {
  /**
   * Seal one y-protocols message, or null when this peer may not send it (a viewer's document
   * update). `hello` marks the first sync request on a relay connection (see sealedSocket.ts).
   */
  seal(
    message: Uint8Array,
    opts?: { hello?: boolean; audience?: boolean },
  ): Promise<Uint8Array | null>;
  /**
   * `seal`, for a relay that checks document frames (relayControl.ts, level 3): a document
   * update goes as `[0, CONTROL_SIGNED_UPDATE, signature, frame]`, the write key's signature
   * over the relay room and the frame's sealed part (all but its trailer), made alongside the
   * trailer's; anything else as `seal` gives it.
   */
  sealForRelay(
    message: Uint8Array,
    opts?: { hello?: boolean; audience?: boolean },
  ): Promise<Uint8Array | null>;
  open(frame: Uint8Array): Promise<Opened>;
  readonly canWrite: boolean;
  /** The relay room this codec's frames go to (a signed snapshot names it). */
  readonly relayRoom: string;
  /** The write key's signature over `bytes` (a snapshot for the relay), or null for a viewer. */
  signForRelay(bytes: Bytes): Promise<Uint8Array | null>;
}

export interface CodecOptions {
  /** This window's presence client id: no frame may speak for it. */
  self?: () => number;
  /** New client ids taken from unsigned (viewers') presence, at most (default 64). */
  maxUnsignedClients?: number;
}

/** Presence states of unsigned frames this codec takes client ids from, at most, by default. */
export const MAX_UNSIGNED_CLIENTS = 64;

export function createFrameCodec(keys: RoomKeys, options: CodecOptions = {}): FrameCodec {
  const presence = presencePolicy(options);
  const ad = (kind: FrameKind) => utf8(`atrium/v1 frame|${keys.room}|${kind}`);
  const toSign = (kind: FrameKind, sealed: Uint8Array) =>
    concat(utf8(`atrium/v1 sign|${keys.room}|${kind}|`), sealed);
  const subtle = globalThis.crypto.subtle;
  async function sealed(
    message: Uint8Array,
    opts: { hello?: boolean; audience?: boolean } = {},
    forRelay: boolean,
  ): Promise<Uint8Array | null> {
    const own = kindOf(message);
    if (own === null) throw new Error('seal: not a message this app sends');
    // A viewer's presence in a large session goes under the audience kind (see keys.ts).
    const kind: FrameKind =
      opts.audience && own === FRAME_KINDS.awareness && !keys.sign ? FRAME_KINDS.audience : own;
    if (kind === FRAME_KINDS.syncUpdate && !keys.sign) return null;
    // Editors sign updates and every presence frame: what an editor's presence may carry (a
    // drag, presenting, the clock's authority) a viewer's may not (see presencePolicy).
    const sign = keys.sign && (kind === FRAME_KINDS.syncUpdate || kind === FRAME_KINDS.awareness);
    const flags = (sign ? SIGNED : 0) | (opts.hello ? HELLO : 0);
    const nonce = randomBytes(12);
    const ct = new Uint8Array(
      await subtle.encrypt(
        { name: 'AES-GCM', iv: nonce, additionalData: ad(kind) },
        keys.seal.get(kind)!,
        concat(Uint8Array.of(flags), message),
      ),
    );
    const body = concat(Uint8Array.of(FRAME_VERSION, kind), nonce, ct);
    // The relay's signature beside the frame's own, both at once (see sealForRelay).
    const [trailer, relaySignature] = await Promise.all([
      sign ? signBytes(keys.sign!, toSign(kind, body.subarray(2))) : randomBytes(SIGNATURE_BYTES),
      forRelay && kind === FRAME_KINDS.syncUpdate
        ? signBytes(keys.sign!, updatePayload(keys.relayRoom, body))
        : null,
    ]);
    const frame = concat(body, trailer);
    return relaySignature ? signedUpdateFrame(relaySignature, frame) : frame;
  }

  return {
    canWrite: keys.canWrite,
    relayRoom: keys.relayRoom,
    signForRelay: async (bytes) => (keys.sign ? signBytes(keys.sign, bytes) : null),
    seal: (message, opts) => sealed(message, opts, false),
    sealForRelay: (message, opts) => sealed(message, opts, true),
    async open(frame) {
      if (!(frame instanceof Uint8Array) || frame.length < FRAME_OVERHEAD)
        return { ok: false, error: 'not a sealed frame' };
      if (frame[0] !== FRAME_VERSION) return { ok: false, error: 'unknown frame version' };
      const kind = frame[1]!;
      if (!isFrameKind(kind)) return { ok: false, error: 'unknown frame kind' };
      const sealed = frame.slice(2, frame.length - SIGNATURE_BYTES);
      const trailer = frame.slice(frame.length - SIGNATURE_BYTES);
      // An update is verified while it is decrypted; presence only when it says it is signed.
      const check = () => verifyBytes(keys.verify, trailer, toSign(kind, sealed));
      const verified = kind === FRAME_KINDS.syncUpdate ? check() : Promise.resolve(false);
      let plain: Uint8Array;
      try {
        plain = new Uint8Array(
          await subtle.decrypt(
            { name: 'AES-GCM', iv: sealed.slice(0, 12), additionalData: ad(kind) },
            keys.seal.get(kind)!,
            sealed.slice(12),
          ),
        );
      } catch {
        await verified;
        return { ok: false, error: 'frame does not open with this room’s key' };
      }
      const flags = plain[0]!;
      const signed = (flags & SIGNED) !== 0;
      if (plain.length < 2) return { ok: false, error: 'truncated frame' };
      let message = plain.subarray(1);
      const own = kindOf(message);
      const audience = kind === FRAME_KINDS.audience;
      if (own !== kind && !(audience && own === FRAME_KINDS.awareness))
        return { ok: false, error: 'frame kind and message differ' };
      // Audience presence is never signed (viewers hold no write key).
      if (audience && signed) return { ok: false, error: 'audience presence cannot be signed' };
      const valid = signed && (kind === FRAME_KINDS.awareness ? await check() : await verified);
      if (kind === FRAME_KINDS.syncUpdate && !valid)
        return {
          ok: false,
          error: signed
            ? 'document update with a wrong signature'
            : 'document update not signed by the session’s write key',
        };
      if (signed && !valid) return { ok: false, error: 'frame with a wrong signature' };
      if (kind === FRAME_KINDS.awareness || audience) {
        try {
          message = presence(message, valid);
        } catch {
          return { ok: false, error: 'malformed awareness message' };
        }
      }
      return { ok: true, kind, message, signed: valid, hello: (flags & HELLO) !== 0 };
    },
  };
}

/** A presence state's fields that only an editor's signed presence may carry. */
function withoutAuthority(state: Record<string, unknown>): void {
  if ('drag' in state) state.drag = null;
  if ('presenting' in state) state.presenting = false;
  delete state.role;
  const c = state.clock as Record<string, unknown> | null | undefined;
  if (c && typeof c === 'object')
    state.clock = {
      status: c.status === 'alone' ? 'alone' : 'syncing',
      established: null,
      ping: c.ping ?? null,
      pongs: {},
    };
}

/**
 * The presence policy of one codec (see the header): `filter(message, signed)` gives the
 * awareness message with what its sender may not say removed. Keeps, across frames, the client
 * ids an editor's signed presence holds and those taken from unsigned presence.
 */
function presencePolicy(o: CodecOptions) {
  const editors = new Set<number>();
  const unsigned = new Set<number>();
  const cap = o.maxUnsignedClients ?? MAX_UNSIGNED_CLIENTS;
  return (message: Uint8Array, signed: boolean): Uint8Array => {
    const d = decoding.createDecoder(message);
    decoding.readVarUint(d); // AWARENESS
    const inner = decoding.createDecoder(decoding.readVarUint8Array(d));
    const n = decoding.readVarUint(inner);
    const kept: [number, number, string][] = [];
    const self = o.self?.();
    for (let i = 0; i < n; i++) {
      const id = decoding.readVarUint(inner);
      const clock = decoding.readVarUint(inner);
      const json = decoding.readVarString(inner);
      if (id === self) continue; // nobody speaks for this window
      let state: unknown = null;
      try {
        state = JSON.parse(json);
      } catch {
        state = null;
      }
      const obj = state && typeof state === 'object' ? (state as Record<string, unknown>) : null;
      if (signed) {
        if (obj?.role === 'editor') editors.add(id);
        kept.push([id, clock, json]);
        continue;
      }
      if (editors.has(id)) continue; // an editor's client id, claimed without its signature
      if (!unsigned.has(id)) {
        if (unsigned.size >= cap) continue;
        unsigned.add(id);
      }
      if (obj) withoutAuthority(obj);
      kept.push([id, clock, JSON.stringify(obj)]);
    }
    const out = encoding.createEncoder();
    encoding.writeVarUint(out, kept.length);
    for (const [id, clock, json] of kept) {
      encoding.writeVarUint(out, id);
      encoding.writeVarUint(out, clock);
      encoding.writeVarString(out, json);
    }
    const msg = encoding.createEncoder();
    encoding.writeVarUint(msg, AWARENESS);
    encoding.writeVarUint8Array(msg, encoding.toUint8Array(out));
    return encoding.toUint8Array(msg);
  };
}
