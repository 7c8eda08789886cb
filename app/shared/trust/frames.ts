/**
 * Sealed frames: every message a peer sends — document sync and updates, awareness (with the
 * session clock), awareness queries — leaves it as one sealed frame, on every path (a WebRTC
 * data channel, on top of DTLS; the relay, which is what keeps the server blind).
 *
 *   frame     = version (1) · kind (1) · nonce (12, fresh random) · AES-GCM-256 ciphertext
 *   AD        = "atrium/v1 frame|<room>|<kind>"  (a frame cannot be moved to another room/kind)
 *   plaintext = flags (1) · [Ed25519 signature (64) when SIGNED] · the y-protocols message
 *   signed    = "atrium/v1 sign|<room>|<kind>|" · message
 *
 * Policy, in `open`: a frame that does not decrypt is refused; a document update (sync step 2 or
 * update) must carry a valid signature by the session's write key, else it is refused, counted
 * and never applied; an awareness frame that is not signed by the write key (a viewer's) loses
 * its device drag before anyone sees it (a viewer cannot move the device on others' screens,
 * even as a preview). A viewer's `seal` refuses to send document updates at all.
 *
 * Replaying a frame inside its room is harmless: Yjs updates are idempotent and awareness
 * ignores older clocks.
 */
import * as decoding from 'lib0/decoding';
import * as encoding from 'lib0/encoding';
import { concat, randomBytes, utf8 } from './bytes.ts';
import {
  FRAME_KINDS,
  isFrameKind,
  signBytes,
  verifyBytes,
  type FrameKind,
  type RoomKeys,
} from './keys.ts';

export const FRAME_VERSION = 1;
/** Bytes a frame adds to its message: header, nonce, GCM tag, flags (and 64 when signed). */
export const FRAME_OVERHEAD = 2 + 12 + 16 + 1;
export const SIGNATURE_BYTES = 64;
const SIGNED = 1;
const HELLO = 2;

/** The y-protocols message types. */
const SYNC = 0,
  AWARENESS = 1,
  QUERY_AWARENESS = 3;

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
  seal(message: Uint8Array, opts?: { hello?: boolean }): Promise<Uint8Array | null>;
  open(frame: Uint8Array): Promise<Opened>;
  readonly canWrite: boolean;
}

export function createFrameCodec(keys: RoomKeys): FrameCodec {
  const ad = (kind: FrameKind) => utf8(`atrium/v1 frame|${keys.room}|${kind}`);
  const toSign = (kind: FrameKind, message: Uint8Array) =>
    concat(utf8(`atrium/v1 sign|${keys.room}|${kind}|`), message);
  const subtle = globalThis.crypto.subtle;

  return {
    canWrite: keys.canWrite,
    async seal(message, opts = {}) {
      const kind = kindOf(message);
      if (kind === null) throw new Error('seal: not a message this app sends');
      if (kind === FRAME_KINDS.syncUpdate && !keys.sign) return null;
      // Editors sign updates and their presence; the signature is inside the ciphertext.
      const sign = keys.sign && (kind === FRAME_KINDS.syncUpdate || kind === FRAME_KINDS.awareness);
      const flags = (sign ? SIGNED : 0) | (opts.hello ? HELLO : 0);
      const sig = sign ? await signBytes(keys.sign!, toSign(kind, message)) : new Uint8Array(0);
      const plain = concat(Uint8Array.of(flags), sig, message);
      const nonce = randomBytes(12);
      const ct = new Uint8Array(
        await subtle.encrypt(
          { name: 'AES-GCM', iv: nonce, additionalData: ad(kind) },
          keys.seal.get(kind)!,
          plain,
        ),
      );
      return concat(Uint8Array.of(FRAME_VERSION, kind), nonce, ct);
    },
    async open(frame) {
      if (!(frame instanceof Uint8Array) || frame.length < FRAME_OVERHEAD)
        return { ok: false, error: 'not a sealed frame' };
      if (frame[0] !== FRAME_VERSION) return { ok: false, error: 'unknown frame version' };
      const kind = frame[1]!;
      if (!isFrameKind(kind)) return { ok: false, error: 'unknown frame kind' };
      let plain: Uint8Array;
      try {
        plain = new Uint8Array(
          await subtle.decrypt(
            { name: 'AES-GCM', iv: frame.slice(2, 14), additionalData: ad(kind) },
            keys.seal.get(kind)!,
            frame.slice(14),
          ),
        );
      } catch {
        return { ok: false, error: 'frame does not open with this room’s key' };
      }
      const flags = plain[0]!;
      const signed = (flags & SIGNED) !== 0;
      const at = signed ? 1 + SIGNATURE_BYTES : 1;
      if (plain.length < at + 1) return { ok: false, error: 'truncated frame' };
      let message = plain.subarray(at);
      if (kindOf(message) !== kind) return { ok: false, error: 'frame kind and message differ' };
      const valid =
        signed && (await verifyBytes(keys.verify, plain.slice(1, at), toSign(kind, message)));
      if (kind === FRAME_KINDS.syncUpdate && !valid)
        return {
          ok: false,
          error: signed
            ? 'document update with a wrong signature'
            : 'document update not signed by the session’s write key',
        };
      if (signed && !valid) return { ok: false, error: 'frame with a wrong signature' };
      if (kind === FRAME_KINDS.awareness && !valid) {
        try {
          message = withoutDrag(message);
        } catch {
          return { ok: false, error: 'malformed awareness message' };
        }
      }
      return { ok: true, kind, message, signed: valid, hello: (flags & HELLO) !== 0 };
    },
  };
}

/**
 * An awareness message with every state's `drag` removed (what a viewer's presence may not
 * carry). The rest of each state (name, pointer, camera, clock) is kept as sent.
 */
export function withoutDrag(message: Uint8Array): Uint8Array {
  const d = decoding.createDecoder(message);
  decoding.readVarUint(d); // AWARENESS
  const inner = decoding.createDecoder(decoding.readVarUint8Array(d));
  const out = encoding.createEncoder();
  const n = decoding.readVarUint(inner);
  encoding.writeVarUint(out, n);
  for (let i = 0; i < n; i++) {
    encoding.writeVarUint(out, decoding.readVarUint(inner)); // client id
    encoding.writeVarUint(out, decoding.readVarUint(inner)); // clock
    const json = decoding.readVarString(inner);
    let state: unknown = null;
    try {
      state = JSON.parse(json);
    } catch {
      state = null;
    }
    if (state && typeof state === 'object' && 'drag' in state)
      (state as Record<string, unknown>).drag = null;
    encoding.writeVarString(out, JSON.stringify(state));
  }
  const msg = encoding.createEncoder();
  encoding.writeVarUint(msg, AWARENESS);
  encoding.writeVarUint8Array(msg, encoding.toUint8Array(out));
  return encoding.toUint8Array(msg);
}
