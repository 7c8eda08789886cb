/**
 * What every panel and input binding of the page is built from: the document and this user's
 * origin, the session, the viewer, the projection (the only writer of the render config) and
 * the commit throttle. Panels write the document (or Awareness) and read `projection.shown`.
 */
import type * as Y from 'yjs';
import type { V3 } from '../../shared/math/vec3.ts';
import type { Session } from '../collab/session.ts';
import type { Committer } from '../scene/commits.ts';
import type { PlaybackControl } from '../scene/playbackControl.ts';
import type { SceneProjection, StudyTiming } from '../scene/sceneProjection.ts';
import type { Viewer } from '../gpu/viewer.ts';

export interface AppContext {
  doc: Y.Doc;
  /** The origin of this user's writes (undo tracks it). */
  me: Session['origin'];
  session: Session;
  viewer: Viewer;
  projection: SceneProjection;
  commits: Committer;
  /** Playback edits: shared through the document, or this window's alone ("Look alone"). */
  playback: PlaybackControl;
  timing: StudyTiming;
  /** The device's home pose: the centre of the MR volume, its axis along +x. */
  home(): { position: V3; axis: V3 };
}

/** A panel's parts: its root element and its disposer. */
export interface Panel {
  root: HTMLElement;
  dispose(): void;
}
