/**
 * The test and benchmark probe, `window.__atrium` (its type: probeTypes.ts). Installed only
 * when the page is opened with `?probe=1`; it holds no patient data. Boot reports its progress
 * to it (`status`) and hands it the running app once the study is open (`attach`).
 */
import * as THREE from 'three';
import type { V3 } from '../../shared/math/vec3.ts';
import type { LutPoint } from '../../shared/schema/lutPresets.ts';
import { readPresence } from '../../shared/scene/presence.ts';
import {
  readScene,
  setChannel,
  setClipPlanes,
  setCrop,
  setOccluder,
  setPlayback,
  setRender,
  type SceneState,
} from '../../shared/scene/sceneDoc.ts';
import { isChannelId } from '../../shared/schema/channels.ts';
import type { AtriumProbe, ProbeConfigure } from './probeTypes.ts';
import { shownBy, snapshot } from '../gpu/referenceView.ts';
import { orbitAbout } from '../gpu/viewer.ts';
import type { StudyShare } from '../collab/studyShare.ts';
import type { TracingOverrides } from '../scene/sceneProjection.ts';
import { planHooks, sliceHooks } from './probeSlices.ts';
import type { RunningApp } from './runningApp.ts';

/** What boot knows before the app runs: readiness and the first error. */
export interface BootStatus {
  ready: boolean;
  allResident: boolean;
  /** ms since navigation: the first frame drawn, and every phase resident. */
  loadTimes: { firstFrameMs: number | null; allResidentMs: number | null };
  error: string | null;
  study: AtriumProbe['study'];
}

const notYet = (): never => {
  throw new Error('the study is not open yet');
};

/** Install `window.__atrium` over the boot status; `attach` adds the running app's hooks. */
export function installProbe(status: BootStatus): {
  attach(app: RunningApp): void;
  attachShare(share: StudyShare): void;
} {
  const probe = {
    get ready() {
      return status.ready;
    },
    get allResident() {
      return status.allResident;
    },
    get loadTimes() {
      return status.loadTimes;
    },
    get error() {
      return status.error;
    },
    get study() {
      return status.study;
    },
    frame: 0,
    mr: { k0: 0, k1: 0, frac: 0 },
    us: null,
    compiledDefines: '',
    uploads: () => ({ bytes: 0, calls: 0 }),
    residency: notYet,
    resolution: notYet,
    snapshot: notYet,
    configure: notYet,
    setCamera: notYet,
    getCamera: notYet,
    compileVariants: notYet,
    nonFinite: notYet,
    renderFloat: notYet,
    caliper: notYet,
    project: notYet,
    timeFrames: notYet,
    playFor: notYet,
    collab: notYet,
    slices: notYet,
    setCrosshair: notYet,
    sliceCheck: notYet,
    standardView: notYet,
    anatomy: notYet,
    clocks: notYet,
    benchWrite: notYet,
    arrivals: notYet,
    persistence: () => [],
    studyTransfer: notYet,
    tamperServing: notYet,
    plan: notYet,
    device: notYet,
    reportInput: notYet,
    loadSession: notYet,
  } as AtriumProbe;
  (window as unknown as { __atrium: AtriumProbe }).__atrium = probe;
  return {
    attach: (app) => Object.assign(probe, appHooks(app, probe)),
    // The transfer exists before the study opens (a study fetched from the peers).
    attachShare(share) {
      probe.studyTransfer = () => share.status();
      probe.tamperServing = (on) => share.tamper(on);
    },
  };
}

function appHooks(app: RunningApp, probe: AtriumProbe): Partial<AtriumProbe> {
  const { viewer, projection: pj } = app.ctx;
  viewer.on('frame', (id) => (probe.frame = id));
  pj.on('frame', (f) => {
    probe.mr = f.mr;
    probe.us = f.us;
  });
  const defines = () => Object.keys(pj.params.defines).sort().join(' ');
  probe.compiledDefines = defines();
  pj.on('change', () => (probe.compiledDefines = defines()));
  return {
    ...renderHooks(app, probe),
    ...viewHooks(app),
    ...syncHooks(app),
    ...sliceHooks(app),
    ...planHooks(app),
    configure: (patch) => configure(app, patch),
    persistence: () => app.collab.persistence(),
  };
}

/** Rendering: uploads, variants, float renders, timed frames, timed playback. */
function renderHooks(app: RunningApp, probe: AtriumProbe): Partial<AtriumProbe> {
  const { viewer, projection: pj, timing } = app.ctx;
  const uploads = () => ({ bytes: viewer.uploads.bytes, calls: viewer.uploads.calls });
  const timeFrames: AtriumProbe['timeFrames'] = (n, mode) => {
    const gl = viewer.renderer.getContext();
    const px = new Uint8Array(4);
    const times: number[] = [];
    const start = pj.position();
    // A new phase every frame is beating: the projection treats it as playback.
    if (mode === 'dynamic') pj.setSession({ beating: true });
    const draw = () => {
      viewer.renderNow();
      gl.readPixels(0, 0, 1, 1, gl.RGBA, gl.UNSIGNED_BYTE, px);
    };
    for (let i = 0; i < n; i++) {
      // 'dynamic': a new phase every frame, as while beating. 'each-phase': the same phases, but
      // each drawn once untimed first, so the timed frame is a still one of that phase.
      if (mode !== 'static') pj.showPosition((start + (i + 1) * 1.37) % timing.mrTimes.length);
      if (mode === 'each-phase') draw();
      const t0 = performance.now();
      draw();
      times.push(performance.now() - t0);
    }
    if (mode === 'dynamic') pj.setSession({ beating: false });
    return times;
  };
  const playFor: AtriumProbe['playFor'] = (ms) =>
    new Promise((done) => {
      const before = uploads();
      const f0 = probe.frame;
      app.playback.setPlaying(true);
      setTimeout(() => {
        app.playback.setPlaying(false);
        const after = uploads();
        done({
          frames: probe.frame - f0,
          uploadBytes: after.bytes - before.bytes,
          uploadCalls: after.calls - before.calls,
        });
      }, ms);
    });
  const nonFinite = () => {
    const f = viewer.renderFloat();
    let nan = 0,
      inf = 0,
      outOfRange = 0;
    for (const v of f) {
      if (Number.isNaN(v)) nan++;
      else if (!Number.isFinite(v)) inf++;
      else if (v < 0 || v > 4) outOfRange++;
    }
    return { nan, inf, outOfRange, pixels: f.length / 4 };
  };
  const { residency: res } = app;
  const residency: AtriumProbe['residency'] = () => ({
    components: res.mrLayout.components,
    level: res.level,
    mrDims: res.mrGrid.dims,
    residentBytes: res.residentBytes,
    ...res.timing,
  });
  return {
    residency,
    resolution: () => viewer.resolution(),
    uploads,
    compileVariants: (sets) => viewer.compileVariants(sets),
    renderFloat: () => viewer.renderFloat(),
    timeFrames,
    playFor,
    nonFinite,
    snapshot: () => snapshot(viewer, app.residency, shownBy(pj)),
  };
}

/** The camera and the screen: project, set and read the camera, the caliper. */
function viewHooks(app: RunningApp): Partial<AtriumProbe> {
  const { viewer } = app.ctx;
  return {
    caliper: () => ({
      points: app.device.caliper.points,
      diameterMm: app.device.caliper.diameterMm,
    }),
    project: (p) => {
      viewer.camera.updateMatrixWorld();
      const v = new THREE.Vector3(...p).project(viewer.camera);
      const r = viewer.renderer.domElement.getBoundingClientRect();
      return [r.left + ((v.x + 1) / 2) * r.width, r.top + ((1 - v.y) / 2) * r.height];
    },
    getCamera: () => app.collab.cameraPose(),
    setCamera: ({ position, target, up, fov, near, far }) => {
      viewer.camera.position.fromArray(position);
      if (up) orbitAbout(viewer.controls, viewer.camera.up.fromArray(up));
      if (fov) viewer.camera.fov = fov;
      if (near) viewer.camera.near = near;
      if (far) viewer.camera.far = far;
      viewer.camera.updateProjectionMatrix();
      viewer.controls.target.fromArray(target);
      viewer.controls.update();
      viewer.requestRender();
    },
  };
}

/** Collaboration: the state across peers, clocks, and the sync bench's writes and arrivals. */
function syncHooks(app: RunningApp): Partial<AtriumProbe> {
  const { ctx } = app;
  const { projection: pj, doc, me, session } = ctx;
  // Recorded only once a bench asked for them (the first call starts recording).
  const arrivals: [number, number][] = [];
  let recording = false;
  doc.on('update', (_u: Uint8Array, origin: unknown) => {
    if (!recording || origin === me) return;
    const pose = doc.getMap('occluder').get('pose');
    if (Array.isArray(pose)) arrivals.push([pose[0] as number, app.wallNow()]);
  });
  return {
    collab: () => ({
      clientId: doc.clientID,
      status: session.status(),
      clock: {
        status: session.clock.status,
        offsetMs: session.clock.offsetMs,
        rttMs: session.clock.rttMs,
        reference: session.clock.reference,
        samples: session.clock.samples,
      },
      scene: { ...pj.scene, comments: readScene(doc, pj.scene).state.comments },
      shown: pj.shown.playback,
      undo: { undo: session.undo.undoStack.length, redo: session.undo.redoStack.length },
      quarantined: pj.quarantined,
      following: app.collab.panel.following,
      participants: [...session.awareness.getStates().entries()]
        .map(([id, st]) => ({ id, presence: readPresence(st) }))
        .filter((x) => x.presence),
      camera: app.collab.cameraPose(),
      devicePosition: [...pj.config.occluder.pose.position] as V3,
      lastPick: app.input.lastPick,
      commentTrust: app.collab.panel.commentTrust(),
    }),
    clocks: () => ({ wall: app.wallNow(), session: session.clock.now(), position: pj.position() }),
    arrivals: () => {
      recording = true;
      return arrivals.splice(0);
    },
    benchWrite: (i) => {
      let bytes = 0;
      const onUpdate = (u: Uint8Array) => (bytes += u.length);
      doc.on('update', onUpdate);
      const home = ctx.home().position;
      setOccluder(
        doc,
        { position: [i, home[1], home[2]], rotation: pj.scene.occluder.rotation },
        me,
      );
      doc.off('update', onUpdate);
      return bytes;
    },
  };
}

/**
 * Tests and benches: document-scope fields go through the writers (as the UI's do), the rest
 * (step, quality, tracing limits, instrumentation) is session-local, through the projection.
 */
function configure(app: RunningApp, p: ProbeConfigure): string {
  const { projection: pj, doc, me, commits } = app.ctx;
  commits.flush();
  const { occluder, channels, luts, lutPoints, clipPlanes, crop, position } = p;
  doc.transact(() => {
    for (const [id, c] of Object.entries(channels ?? {}))
      if (isChannelId(id)) setChannel(doc, id, c, me);
    const render = {
      shading: p.shading,
      jitter: p.jitter,
      skipping: p.skipping,
      interpolation: p.temporalInterpolation,
    };
    const defined = Object.fromEntries(Object.entries(render).filter(([, v]) => v !== undefined));
    if (Object.keys(defined).length) setRender(doc, defined, me);
    if (clipPlanes) setClipPlanes(doc, clipPlanes, me);
    if (crop) setCrop(doc, crop, me);
    for (const [id, name] of Object.entries(luts ?? {}))
      if (isChannelId(id)) setChannel(doc, id, { lut: name }, me);
    for (const [id, pts] of Object.entries(lutPoints ?? {}))
      if (isChannelId(id)) setChannel(doc, id, { points: (pts as LutPoint[] | null) ?? null }, me);
    if (occluder) {
      const { pose, shape, visible, opacity } = occluder;
      const patch: Partial<SceneState['occluder']> = {
        ...(visible !== undefined && { visible }),
        ...(opacity !== undefined && { opacity }),
        ...(pose?.position && { position: pose.position }),
        ...(pose?.rotation && { rotation: pose.rotation }),
        ...(pose?.scale !== undefined && { scale: pose.scale }),
        ...(shape?.size && { waistMm: shape.size.waistDiameterMm }),
        ...(shape?.cableAttached !== undefined && { cableAttached: shape.cableAttached }),
      };
      setOccluder(doc, patch, me);
    }
    if (position !== undefined) setPlayback(doc, { playing: false, phaseAtAnchor: position }, me);
  }, me);
  const tracing: TracingOverrides = { ...pj.session.tracing };
  for (const k of [
    'maxSteps',
    'jitterSeed',
    'countFetches',
    'phong',
    'earlyStopAlpha',
    'shadeMinAlpha',
    'gradient',
  ] as const)
    if (p[k] !== undefined) Object.assign(tracing, { [k]: p[k] });
  if (occluder) {
    const { maxSteps, epsilonMm, color, brightness, shape } = occluder;
    const local = Object.entries({ maxSteps, epsilonMm, color, brightness }).filter(
      ([, v]) => v !== undefined,
    );
    tracing.occluder = { ...tracing.occluder, ...Object.fromEntries(local) };
    const { size: _size, cableAttached: _cable, ...shapeLocal } = shape ?? {};
    tracing.shape = { ...tracing.shape, ...shapeLocal };
  }
  pj.setSession({
    tracing,
    ...(p.quality && { quality: p.quality }),
    ...(p.stepMm !== undefined && { stepOverrideMm: p.stepMm }),
  });
  if (position !== undefined) pj.showPosition(position);
  return Object.keys(pj.params.defines).sort().join(' ');
}
