/**
 * What the blind relay can check of what its members send, holding no key and parsing no Yjs: a
 * frame's shape, and the session writer's signatures, by the write public key the relay room's
 * name carries (app/shared/trust/relayControl.ts). A document frame signed for the relay (level
 * 3) or a signed snapshot that fails says why, and the relay closes its sender.
 */
import { createPublicKey, verify as verifySignature, type KeyObject } from 'node:crypto';
import { FRAME_OVERHEAD, FRAME_VERSION, SIGNATURE_BYTES } from '../app/shared/trust/frames.ts';
import { FRAME_KINDS } from '../app/shared/trust/keys.ts';
import { toB64url } from '../app/shared/trust/bytes.ts';
import {
  parseSignedSnapshot,
  parseSignedUpdate,
  snapshotPayload,
  updatePayload,
  writerOf,
} from '../app/shared/trust/relayControl.ts';

/** The relay room's writer as a key to verify by (from the room's name), or null. */
function writerKey(room: string): KeyObject | null {
  const raw = writerOf(room);
  if (!raw) return null;
  try {
    return createPublicKey({
      key: { kty: 'OKP', crv: 'Ed25519', x: toB64url(raw) },
      format: 'jwk',
    });
  } catch {
    return null;
  }
}

/** A sealed document frame (kind syncUpdate) by its first bytes and length. */
export const isSealedUpdate = (f: Uint8Array) =>
  f.length >= FRAME_OVERHEAD && f[0] === FRAME_VERSION && f[1] === FRAME_KINDS.syncUpdate;

type Checked<T> = ({ ok: true } & T) | { ok: false; why: string };

export interface WriterChecks {
  /** Whether the room's name carries a writer (an older build's names do not). */
  namesWriter(room: string): boolean;
  /** `[0, CONTROL_SIGNED_UPDATE, signature, frame]`: the frame, if the writer signed it. */
  update(room: string, bytes: Uint8Array): Checked<{ frame: Buffer }>;
  /** `[0, CONTROL_SIGNED_SNAPSHOT, t, signature, frame]`: its time and frame, if signed so. */
  snapshot(room: string, bytes: Uint8Array): Checked<{ t: number; frame: Buffer }>;
  /** The room is no longer held here: its key goes. */
  forget(room: string): void;
}

export function createWriterChecks(maxFrameBytes: number): WriterChecks {
  /** Each room's writer, imported once while the room is held. */
  const writers = new Map<string, KeyObject | null>();
  const keyOf = (room: string) => {
    if (!writers.has(room)) writers.set(room, writerKey(room));
    return writers.get(room)!;
  };
  const fits = (f: Uint8Array) => isSealedUpdate(f) && f.length <= maxFrameBytes;
  return {
    namesWriter: (room) => keyOf(room) !== null,
    update(room, bytes) {
      const u = parseSignedUpdate(bytes);
      if (!u || !fits(u.sealed)) return { ok: false, why: 'not a sealed document frame' };
      const key = keyOf(room);
      if (!key) return { ok: false, why: 'this relay room names no writer' };
      // Signed over the frame's sealed part, all but the trailer (its signature for the members).
      const body = u.sealed.subarray(0, u.sealed.length - SIGNATURE_BYTES);
      if (!verifySignature(null, updatePayload(room, body), key, u.signature))
        return { ok: false, why: 'document frame not signed by the session’s writer' };
      return { ok: true, frame: Buffer.from(u.sealed) };
    },
    snapshot(room, bytes) {
      // The relay cannot read it, only check its shape and that the session's write key — the
      // one the room's name carries — signed it, its time and room.
      const snap = parseSignedSnapshot(bytes);
      if (!snap || !fits(snap.sealed)) return { ok: false, why: 'not a sealed snapshot' };
      const key = keyOf(room);
      if (!key) return { ok: false, why: 'this relay room names no writer' };
      if (
        !verifySignature(null, snapshotPayload(room, snap.time, snap.sealed), key, snap.signature)
      )
        return { ok: false, why: 'snapshot not signed by the session’s writer' };
      return { ok: true, t: snap.t, frame: Buffer.from(snap.sealed) };
    },
    forget: (room) => void writers.delete(room),
  };
}
