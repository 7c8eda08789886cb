/**
 * Applying an untrusted Yjs update, in one place: every path a remote update arrives by (both
 * providers' message handlers, the relay, the store) goes through `tryApplyUpdate`, or through
 * `checkUpdate` where a provider applies it itself right after. An update is size-capped and
 * decoded whole before anything is integrated (Yjs integrates structs before it reads the
 * delete set, so a decode check first is what keeps a truncated update from half-applying),
 * then applied; whatever fails is rejected whole and the document is unchanged.
 */
import * as Y from 'yjs';
import { MAX_UPDATE_BYTES } from '../schema/limits.ts';

export type ApplyResult = { ok: true } | { ok: false; error: string };

/** Why an update must be refused (not bytes, over the cap, not decodable), or null. */
export function checkUpdate(update: unknown, maxBytes = MAX_UPDATE_BYTES): string | null {
  if (!(update instanceof Uint8Array)) return 'update is not bytes';
  if (update.length > maxBytes)
    return `update of ${update.length} bytes is over the ${maxBytes}-byte cap`;
  try {
    Y.decodeUpdate(update);
  } catch (e) {
    return `malformed update (${(e as Error).message})`;
  }
  return null;
}

/** Check, then apply with `origin`; an update that fails either is not applied at all. */
export function tryApplyUpdate(
  doc: Y.Doc,
  update: Uint8Array,
  origin: unknown,
  maxBytes = MAX_UPDATE_BYTES,
): ApplyResult {
  const why = checkUpdate(update, maxBytes);
  if (why) return { ok: false, error: why };
  try {
    Y.applyUpdate(doc, update, origin);
  } catch (e) {
    return { ok: false, error: `malformed update (${(e as Error).message})` };
  }
  return { ok: true };
}
