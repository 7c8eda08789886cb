/**
 * The projection: document (+ presence + session) → the render config → the viewer. It is the
 * only writer of the render config (DESIGN.md "the renderer is a projection of state and never
 * a second copy of it"): panels write the document, or Awareness for a drag, and show a value
 * mid-drag through `preview`, a session-scope overlay on the validated scene that this module
 * folds in like any other state.
 *
 * What is shown = readScene(doc) (invalid remote values keep the last valid one, counted)
 *   ⊕ a colleague's drag in progress (Awareness) ⊕ this window's previews (session).
 * The config = the session's tracing settings ⊕ projectScene(shown) ⊕ the quality preset's step.
 */
import type * as Y from 'yjs';
import type { Awareness } from 'y-protocols/awareness';
import { DEFAULT_LUTS, type LutPoint } from '../../shared/schema/lutPresets.ts';
import {
  defaultVolumeConfig,
  QUALITY_PRESETS,
  volumeMaterialParams,
  type OccluderConfig,
  type QualityPreset,
  type VolumeConfig,
  type VolumeParams,
} from '../../shared/render/volumeParams.ts';
import { readScene, type SceneState } from '../../shared/scene/sceneDoc.ts';
import { projectScene } from '../../shared/scene/project.ts';
import { readPresence, type Presence } from '../../shared/scene/presence.ts';
import { changedRoots } from '../../shared/scene/changes.ts';
import type { ChannelId } from '../../shared/schema/channels.ts';
import type { OccluderShape } from '../../shared/occluder/sdf.ts';
import {
  frameAt,
  toFrame,
  toWorld,
  type Pose,
  type SeptalFrame,
  type TrackPoint,
} from '../../shared/plan/track.ts';
import type { Residency } from '../gpu/residency.ts';
import { createViewerSync, pointsOf, type Frame, type StudyTiming } from './viewerSync.ts';

export type { Frame, StudyTiming } from './viewerSync.ts';
import type { Viewer } from '../gpu/viewer.ts';
import { canPrecomputeGradient } from '../gpu/gradientTexture.ts';

/** Session-local tracing settings (tests and benches set them; never in the document). */
export interface TracingOverrides {
  maxSteps?: number;
  /** The preset's shading economies, overridden (the bench measures each). */
  earlyStopAlpha?: number;
  shadeMinAlpha?: number;
  gradient?: VolumeConfig['gradient'];
  phong?: VolumeConfig['phong'];
  jitterSeed?: number;
  countFetches?: boolean;
  occluder?: Partial<Pick<OccluderConfig, 'maxSteps' | 'epsilonMm' | 'color' | 'brightness'>>;
  shape?: Partial<Omit<OccluderShape, 'size' | 'cableAttached'>>;
}

export interface SessionSettings {
  quality: QualityPreset;
  /** A cheaper preset while the camera moves, refined when idle. */
  interacting: boolean;
  /** Frames of changing phase drawn outside playback (the bench's timed beating). */
  beating?: boolean;
  /** The context can render the precomputed gradient (a half-float target). */
  precomputedGradient?: boolean;
  /** Tests and benches: an explicit step instead of the preset's. */
  stepOverrideMm: number | null;
  tracing: TracingOverrides;
}

export interface ProjectionEvents {
  /** The projected state changed: controls refresh from `shown`. */
  change: () => void;
  /** A new frame is on screen (every animated frame while playing). */
  frame: (f: Frame) => void;
}

export interface SceneProjection {
  /** The validated document state (what every peer holds). */
  readonly scene: SceneState;
  /** What this window shows: the scene with a colleague's drag and this window's previews. */
  readonly shown: SceneState;
  /** The render config, derived; read-only to everyone else. */
  readonly config: Readonly<VolumeConfig>;
  readonly params: VolumeParams;
  readonly lutRgba: Uint8Array;
  readonly frame: Frame;
  readonly session: Readonly<SessionSettings>;
  /** Values of the document this window refused to apply. */
  readonly quarantined: number;
  /** The control points a channel's table is drawn from (edited or its preset's). */
  points(id: ChannelId): readonly LutPoint[];
  /** The preset a channel shows: the document's, or the study's scanner's default for it. */
  preset(id: ChannelId): string;
  /** Show `apply` over the scene until `endPreview(key)` (or a prefix of it). */
  preview(key: string, apply: (s: SceneState) => void): void;
  endPreview(keyPrefix: string): void;
  setSession(patch: Partial<SessionSettings>): void;
  /** The phase position now, from the shared clock. */
  position(): number;
  /** Put a phase position on screen (a paused heart, a bench's frame). */
  showPosition(pos: number): void;
  /** Every phase 0 is resident: start drawing. */
  start(res: Residency): void;
  /** More phases arrived: their value ranges widen the occupancy grid. */
  rangesGrew(): void;
  /** Project now (synchronously). */
  project(): void;
  /** The septum at the defect per MR phase (the plan's track), which a 'septum' pose is relative to. */
  setTrack(track: TrackPoint[] | null): void;
  /** The septal frame at the phases on screen; null until the plan has measured it. */
  septalFrame(): SeptalFrame | null;
  /**
   * A world pose as the document stores it for a device in `frame`: unchanged for 'world', the
   * offset from the septal frame on screen for 'septum' (null while that is not measured).
   */
  toStored(pose: Pose, frame: SceneState['occluder']['frame']): Pose | null;
  on<K extends keyof ProjectionEvents>(event: K, fn: ProjectionEvents[K]): () => void;
  dispose(): void;
}

/** The first colleague's drag in progress, by client id (deterministic across windows). */
function remoteDrag(awareness: Awareness, self: number): Presence['drag'] {
  const states = [...awareness.getStates().entries()].sort((x, y) => x[0] - y[0]);
  for (const [id, st] of states) {
    const d = id === self ? null : readPresence(st)?.drag;
    if (d) return d;
  }
  return null;
}

/** The render config for what is shown: session settings, then the scene's fields. Pure. */
function configFor(shown: SceneState, session: SessionSettings, timing: StudyTiming) {
  const config = defaultVolumeConfig();
  const preset = session.interacting ? 'interactive' : session.quality;
  const { stepVoxels, ...economies } = QUALITY_PRESETS[preset];
  Object.assign(config, economies);
  const { occluder, shape, ...top } = session.tracing;
  Object.assign(config, top);
  // The precomputed gradient is a GPU pass per phase: for still frames only. While the heart
  // beats or the user drags, differences on the fly (simulate only what the moment calls for).
  if (
    config.gradient === 'texture' &&
    (session.interacting ||
      session.beating ||
      shown.playback.playing ||
      session.precomputedGradient === false)
  )
    config.gradient = 'central';
  Object.assign(config.occluder, occluder);
  Object.assign(config.occluder.shape, shape);
  const projected = projectScene(shown, config, DEFAULT_LUTS, timing.image);
  config.stepMm = session.stepOverrideMm ?? stepVoxels * timing.minSpacingMm;
  return { config, ...projected };
}

export function createSceneProjection(opts: {
  doc: Y.Doc;
  awareness: Awareness;
  /** The session clock, ms. */
  now: () => number;
  /** What the document does not hold yet (the study's heart rate, the device's home pose). */
  base: SceneState;
  viewer: Viewer;
  timing: StudyTiming;
}): SceneProjection {
  const { doc, awareness, timing } = opts;
  let track: TrackPoint[] | null = null;
  const septal = (f: Frame): SeptalFrame | null =>
    track && Math.max(f.mr.k0, f.mr.k1) < track.length ? frameAt(track, f.mr) : null;
  /** A device in the septum's frame, in world space at frame f (hidden until the track exists). */
  function placeDevice(s: SceneState, f: Frame) {
    if (s.occluder.frame !== 'septum') return;
    const sf = septal(f);
    if (!sf) {
      s.occluder.visible = false;
      return;
    }
    Object.assign(s.occluder, toWorld(sf, s.occluder));
  }
  /** While the heart beats, a device that follows the septum moves with every frame. */
  function followFrame(f: Frame) {
    if (!shown || scene.occluder.frame !== 'septum' || !track) return;
    const next = compose(f);
    const o = next.occluder,
      was = shown.occluder;
    if (
      o.visible === was.visible &&
      `${o.position}|${o.rotation}` === `${was.position}|${was.rotation}`
    )
      return;
    shown = next;
    projected = configFor(shown, session, timing);
    params = volumeMaterialParams(projected.config, {
      hasUltrasound: timing.hasUs,
      mrLayout: timing.mrLayout,
    });
    sync.setParams(params);
  }
  /**
   * What is shown: the scene, a colleague's drag, this window's previews; a device that follows
   * the septum placed at the frame shown (`f`, or the one the scene will show) unless a drag or
   * a preview gave it a pose of its own.
   */
  function compose(f: Frame | null): SceneState {
    // Comments never change the image and are not previewed: shared, not copied.
    const { comments, ...rest } = scene;
    const next: SceneState = { ...structuredClone(rest), comments };
    const stored = `${next.occluder.position}|${next.occluder.rotation}`;
    // A colleague's drag in progress shows live (the document gets it on release).
    const drag = remoteDrag(awareness, doc.clientID);
    if (drag) Object.assign(next.occluder, { position: drag.position, rotation: drag.rotation });
    for (const apply of previews.values()) apply(next);
    if (!drag && `${next.occluder.position}|${next.occluder.rotation}` === stored)
      placeDevice(next, f ?? sync.frameOf(next));
    return next;
  }
  const sync = createViewerSync(opts.viewer, timing, opts.now, (f) => followFrame(f));
  const changeListeners = new Set<() => void>();
  const previews = new Map<string, (s: SceneState) => void>();
  const session: SessionSettings = {
    precomputedGradient: canPrecomputeGradient(opts.viewer.renderer),
    quality: 'standard',
    interacting: false,
    stepOverrideMm: null,
    tracing: {},
  };
  let scene = readScene(doc, opts.base).state;
  let shown = scene;
  let projected = configFor(shown, session, timing);
  let params = volumeMaterialParams(projected.config, {
    hasUltrasound: timing.hasUs,
    mrLayout: timing.mrLayout,
  });
  let quarantined = 0;

  function project() {
    // Absent fields are the study's defaults (an undo can remove one); invalid ones keep what was shown.
    const r = readScene(doc, opts.base, scene);
    scene = r.state;
    const next = compose(null);
    shown = next;
    projected = configFor(shown, session, timing);
    quarantined = r.quarantined.length + projected.rejected.length;
    params = volumeMaterialParams(projected.config, {
      hasUltrasound: timing.hasUs,
      mrLayout: timing.mrLayout,
    });
    sync.apply(shown, projected.config, params, projected);
    for (const f of changeListeners) f();
  }
  const offDoc = onProjectedChange(doc, awareness, project);
  project();

  return {
    get scene() {
      return scene;
    },
    get shown() {
      return shown;
    },
    get config() {
      return projected.config;
    },
    get params() {
      return params;
    },
    get lutRgba() {
      return sync.lutRgba;
    },
    get frame() {
      return sync.frame;
    },
    get session() {
      return session;
    },
    get quarantined() {
      return quarantined;
    },
    points: (id) => pointsOf(projected, id),
    preset: (id) => projected.luts[id],
    // Synchronous: a commit that follows reads `shown` with the preview in it.
    preview(key, apply) {
      previews.set(key, apply);
      project();
    },
    endPreview(prefix) {
      const keys = [...previews.keys()].filter((k) => k.startsWith(prefix));
      for (const k of keys) previews.delete(k);
      if (keys.length) project();
    },
    setSession(patch) {
      Object.assign(session, patch);
      project();
    },
    position: sync.position,
    showPosition: sync.showPosition,
    start(res) {
      sync.start(res, params);
      sync.showPosition(shown.playback.playing ? sync.position() : shown.playback.phaseAtAnchor);
    },
    rangesGrew: sync.rangesGrew,
    project,
    setTrack(t) {
      track = t;
      project();
    },
    septalFrame: () => septal(sync.frame),
    toStored(pose, frame) {
      if (frame === 'world') return pose;
      const sf = septal(sync.frame);
      return sf ? toFrame(sf, pose) : null;
    },
    on(event, fn) {
      const set = (event === 'change' ? changeListeners : sync.frameListeners) as Set<typeof fn>;
      set.add(fn);
      return () => void set.delete(fn);
    },
    dispose() {
      offDoc();
      sync.dispose();
      previews.clear();
    },
  };
}

/**
 * Schedule `project` for what can change the image: a transaction that touched more than the
 * comments, or a colleague's drag. It runs in a microtask — after the providers have sent the
 * update (they listen to 'update', which follows 'afterTransaction') and once for a burst.
 */
function onProjectedChange(doc: Y.Doc, awareness: Awareness, project: () => void): () => void {
  let queued = false;
  const schedule = () => {
    if (queued) return;
    queued = true;
    queueMicrotask(() => {
      queued = false;
      project();
    });
  };
  const onTransaction = (tr: Y.Transaction) => {
    const roots = changedRoots(doc, tr);
    if (roots.size && !(roots.size === 1 && roots.has('comments'))) schedule();
  };
  let dragKey = 'null';
  const onAwareness = () => {
    const k = JSON.stringify(remoteDrag(awareness, doc.clientID));
    if (k !== dragKey) {
      dragKey = k;
      schedule();
    }
  };
  doc.on('afterTransaction', onTransaction);
  awareness.on('change', onAwareness);
  return () => {
    doc.off('afterTransaction', onTransaction);
    awareness.off('change', onAwareness);
  };
}
