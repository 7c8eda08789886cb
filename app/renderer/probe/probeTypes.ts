/**
 * The type of the page's test and benchmark probe (`window.__atrium`, installed only with
 * `?probe=1`): the tests import it instead of re-declaring it. Types only, importing only pure
 * modules, so the Node-side test code can read it.
 */
import type { TransferStatus } from '../../shared/study/peerTransfer.ts';
import type { V3 } from '../../shared/math/vec3.ts';
import type { PhasePair } from '../../shared/render/playback.ts';
import type { VolumeParams } from '../../shared/render/volumeParams.ts';
import type { CameraPose, SceneState } from '../../shared/scene/sceneDoc.ts';
import type { Presence } from '../../shared/scene/presence.ts';
import type { ReportInput } from '../../shared/plan/report.ts';

/** The GPU's pixels and every number the CPU reference needs to redraw them. */
export interface ProbeSnapshot {
  width: number;
  height: number;
  pixelsBase64: string;
  invViewProj: number[];
  cameraPosition: [number, number, number];
  worldToTex: number[];
  worldToUsTex: number[] | null;
  params: VolumeParams;
  refStepMm: number;
  background: [number, number, number];
  lut: number[];
  mr: PhasePair;
  us: PhasePair | null;
  renderer: string;
  pixelAngle: number;
  /** The residency's resolution level (0 = the study's own grids). */
  level: number;
}

export interface ProbeCollab {
  clientId: number;
  status: {
    online: boolean;
    signalingConnected: boolean;
    relayConnected: boolean;
    directPeers: number;
    participants: number;
    transport: string;
    invite: { room: string } | null;
    rejectedUpdates: number;
    rejectReasons: string[];
    role: 'editor' | 'viewer' | null;
    refusedLocalWrites: number;
    relayMembers: number;
    relayFallback: boolean;
    largeSession: boolean;
  };
  clock: {
    status: string;
    offsetMs: number;
    rttMs: number | null;
    reference: number | null;
    samples: number;
  };
  /** The validated scene with every comment. */
  scene: SceneState;
  /** What this window shows (the scene with its previews, a drag, looking alone). */
  shown: SceneState['playback'];
  /** This user's undo and redo stack depths. */
  undo: { undo: number; redo: number };
  quarantined: number;
  following: number | null;
  participants: { id: number; presence: Presence | null }[];
  camera: CameraPose;
  devicePosition: V3;
  /** Comments as shown (as their authors signed them), each one's authorship, refused changes. */
  commentTrust: {
    shown: Record<string, { author: string; text: string }>;
    authorship: Record<string, string>;
    refusedChanges: number;
  };
  lastPick: V3 | null;
}

/**
 * What a test or bench may change: the document-scope fields go through the writers (as the
 * UI's do), the rest (step, quality, tracing limits, instrumentation) is session-local.
 */
export interface ProbeConfigure {
  quality?: 'interactive' | 'standard' | 'reference';
  stepMm?: number | null;
  position?: number;
  luts?: Record<string, string>;
  lutPoints?: Record<string, { x: number; r: number; g: number; b: number; a: number }[] | null>;
  channels?: Record<string, { visible?: boolean; blend?: number; brightness?: number }>;
  shading?: boolean;
  jitter?: boolean;
  skipping?: boolean;
  temporalInterpolation?: boolean;
  clipPlanes?: [number, number, number, number][];
  crop?: { min: V3; max: V3 };
  maxSteps?: number;
  jitterSeed?: number;
  countFetches?: boolean;
  phong?: { ambient: number; diffuse: number; specular: number; shininess: number };
  earlyStopAlpha?: number;
  shadeMinAlpha?: number;
  gradient?: 'central' | 'forward';
  occluder?: {
    visible?: boolean;
    opacity?: number;
    pose?: { position?: V3; rotation?: [number, number, number, number]; scale?: number };
    shape?: { size?: { waistDiameterMm: number }; cableAttached?: boolean } & Record<
      string,
      unknown
    >;
    maxSteps?: number;
    epsilonMm?: number;
    color?: [number, number, number];
    brightness?: number;
  };
}

export interface AtriumProbe {
  ready: boolean;
  allResident: boolean;
  /** ms since navigation: the first frame drawn, and every phase resident. */
  loadTimes: { firstFrameMs: number | null; allResidentMs: number | null };
  frame: number;
  error: string | null;
  mr: PhasePair;
  us: PhasePair | null;
  /** The compiled variant's defines, sorted, space-separated. */
  compiledDefines: string;
  /** The open study: its label, package id (sha256 of its manifest), MR phase count and grid. */
  study: { label: string; id: string; mrPhases: number; mrDims: readonly number[] } | null;
  uploads(): { bytes: number; calls: number };
  /**
   * The residency: bytes per MR voxel (texel components), resolution level, texture bytes on the
   * GPU, and ms from the start of loading to phase 0 and to every phase resident.
   */
  residency(): {
    components: number;
    level: number;
    mrDims: readonly number[];
    residentBytes: number;
    firstMs: number | null;
    allMs: number | null;
    workers: number;
  };
  /** The viewer's resolution scale now (below 1 while moving on a slow renderer). */
  resolution(): { scale: number; fullFrameMs: number | null; targetMs: number };
  snapshot(): ProbeSnapshot;
  /** Returns the compiled defines after the change. */
  configure(patch: ProbeConfigure): string;
  setCamera(pose: {
    position: number[];
    target: number[];
    up?: number[];
    fov?: number;
    near?: number;
    far?: number;
  }): void;
  getCamera(): CameraPose;
  compileVariants(sets: Record<string, string>[]): { defines: string; log: string }[];
  /** Counts of NaN / ±Inf / out-of-[0, 4] values in a float render of the current view. */
  nonFinite(): { nan: number; inf: number; outOfRange: number; pixels: number };
  /** Float render, RGBA, bottom row first. */
  renderFloat(): Float32Array;
  caliper(): { points: readonly V3[]; diameterMm: number | null };
  /** World point → page CSS pixels (tests click on anatomy they know the position of). */
  project(p: V3): [number, number];
  /** Bench: draw n frames synchronously (each finished by a 1-pixel read), ms per frame. */
  timeFrames(n: number, mode: 'static' | 'dynamic' | 'each-phase'): number[];
  /** Bench: play for ms of wall time; frames drawn and bytes uploaded meanwhile. */
  playFor(ms: number): Promise<{ frames: number; uploadBytes: number; uploadCalls: number }>;
  collab(): ProbeCollab;
  /** Sync bench: this window's clock readings at one instant. */
  clocks(): { wall: number; session: number; position: number };
  /** Sync bench: write change i (the device's x, mm); the update's byte length. */
  benchWrite(i: number): number;
  /** Sync bench: wall-clock arrival times of remote device-x values (recording starts on call). */
  arrivals(): [number, number][];
  /** Local persistence adapters in use: key, kind, refused writes. */
  persistence(): { key: string; kind: string; errors: string[] }[];
  /** The slice views: open, crosshair, each pane's plane (world mm) and size (CSS px). */
  slices(): ProbeSlices;
  /** Put the slice views' crosshair at a world point (mm). */
  setCrosshair(p: V3): void;
  /**
   * One pane's slice as the GPU drew it (grey, before overlays; masks outlined or not) and the
   * CPU's float64 twin of the same samples (trilinear on the resident data, same window).
   */
  sliceCheck(
    pane: ProbePane,
    masks: boolean,
  ): {
    width: number;
    height: number;
    gpu: number[];
    cpu: number[];
    /** GPU pixels in each mask's outline colour. */
    outline: Record<string, number>;
  } | null;
  /** The Views section's standard views: go to one; the panel's line. */
  standardView(id: 'la-en-face' | 'ra-en-face' | 'four-chamber' | 'short-axis' | 'front'): string;
  /** The study's septal plane and LV axis at the phase on screen, as the views use them. */
  anatomy(): {
    septum: { normal: V3; center: V3; rmsMm: number } | null;
    lv: { axis: V3; center: V3 } | null;
  } | null;
  /** The closure plan as the panel shows it: progress, per-phase measures, fit warnings. */
  plan(): ProbePlan;
  /** The report CLI: merge a session snapshot's document (one Yjs update, base64). */
  loadSession(updateBase64: string): void;
  /**
   * The plan report's input, built as the Plan report button builds it (`reportHtml` writes
   * its page; `npm run report` and `npm run export` take it from here).
   */
  reportInput(): Promise<ReportInput>;
  /** The device as drawn now (world) and as the document stores it, with its frame. */
  device(): {
    shown: { position: V3; rotation: number[]; visible: boolean };
    stored: { position: V3; rotation: number[]; frame: string };
  };
  /** The study transfer: fetching from the peers, serving them. */
  studyTransfer(): TransferStatus & { serving: boolean; kept: boolean };
  /** Tests: serve damaged chunk bytes (a hostile peer). */
  tamperServing(on: boolean): void;
}

export interface ProbePlan {
  done: number;
  total: number;
  error: string | null;
  phases:
    | {
        ok: boolean;
        reason?: string;
        center?: V3;
        normal?: V3;
        maxDiameterMm?: number;
        minDiameterMm?: number;
        rimsMm?: Record<string, number | null>;
        ms: number;
      }[]
    | null;
  largest: { phase: number; maxDiameterMm: number } | null;
  rimSources: Record<string, string> | null;
  warnings: { id: string; severity: string; phases: number[]; text: string }[];
  suggestion: string | null;
}

export type ProbePane = 'axial' | 'coronal' | 'sagittal' | 'oblique';

export interface ProbeSlices {
  open: boolean;
  crosshair: V3;
  drawn: number;
  planes: Record<
    ProbePane,
    { origin: V3; right: V3; up: V3; normal: V3; width: number; height: number } | null
  >;
  /** Each pane's canvas, page CSS pixels. */
  rects: Record<ProbePane, { x: number; y: number; width: number; height: number }>;
}

/** `window` as the tests see it in `page.evaluate`. */
export type ProbeWindow = { __atrium: AtriumProbe };
