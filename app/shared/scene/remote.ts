/**
 * Applying an untrusted update: size-capped, tried on a scratch copy first, so a truncated,
 * random or hostile update is rejected whole and the live document is never half-changed.
 */
import * as Y from 'yjs';
import { readScene } from './sceneDoc.ts';

export const MAX_UPDATE_BYTES = 1024 * 1024;

export type ApplyResult = { ok: true; quarantined: string[] } | { ok: false; error: string };

export function applyRemoteUpdate(doc: Y.Doc, update: Uint8Array, origin: unknown): ApplyResult {
  if (!(update instanceof Uint8Array)) return { ok: false, error: 'update is not bytes' };
  if (update.length > MAX_UPDATE_BYTES)
    return {
      ok: false,
      error: `update of ${update.length} bytes is over the ${MAX_UPDATE_BYTES}-byte cap`,
    };
  const scratch = new Y.Doc({ gc: false });
  try {
    Y.applyUpdate(scratch, Y.encodeStateAsUpdate(doc));
    const before = Y.encodeStateVector(scratch);
    Y.applyUpdate(scratch, update);
    // An update whose dependencies are missing is held pending by Yjs, not integrated: fine.
    void before;
  } catch (e) {
    return { ok: false, error: `malformed update (${(e as Error).message})` };
  } finally {
    scratch.destroy();
  }
  try {
    Y.applyUpdate(doc, update, origin);
  } catch (e) {
    return { ok: false, error: `malformed update (${(e as Error).message})` };
  }
  return { ok: true, quarantined: readScene(doc).quarantined };
}
