/**
 * Where this window's playback edits go. Normally to the document — the phase is shared, every
 * peer sees what one steps to. "Look alone" keeps them in this window instead: the playback shown
 * here becomes a local overlay on the projection (play, pause, step, the slider, a comment's
 * phase), the others stay where the document is, and "Back to the shared phase" drops the overlay.
 */
import { setPlayback, type SceneState } from '../../shared/scene/sceneDoc.ts';
import type * as Y from 'yjs';
import type { SceneProjection } from './sceneProjection.ts';

type Playback = SceneState['playback'];

export interface PlaybackControl {
  readonly alone: boolean;
  setAlone(on: boolean): void;
  /** Write playback: to the document, or while alone to this window's overlay. */
  write(patch: Partial<Playback>): void;
  onAlone(fn: (alone: boolean) => void): () => void;
}

export function createPlaybackControl(
  doc: Y.Doc,
  me: unknown,
  pj: Pick<SceneProjection, 'shown' | 'preview' | 'endPreview'>,
): PlaybackControl {
  let local: Playback | null = null;
  const listeners = new Set<(alone: boolean) => void>();
  const show = () => {
    const l = local!;
    pj.preview('alone', (s) => Object.assign(s.playback, l));
  };
  return {
    get alone() {
      return local !== null;
    },
    setAlone(on) {
      if (on === (local !== null)) return;
      if (on) {
        local = { ...pj.shown.playback };
        show();
      } else {
        local = null;
        pj.endPreview('alone');
      }
      for (const fn of listeners) fn(on);
    },
    write(patch) {
      if (!local) return setPlayback(doc, patch, me);
      local = { ...local, ...patch };
      show();
    },
    onAlone(fn) {
      listeners.add(fn);
      return () => void listeners.delete(fn);
    },
  };
}
