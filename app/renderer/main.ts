/**
 * Renderer entry, shared by the Electron window and the browser build. Opens the study named by
 * ?study=<url> (default: the demo phantom served at ./study/), shows phase 0 as soon as it is
 * resident, streams the other phases in, and plays the heart at the study's heart rate.
 *
 * State ownership (DESIGN.md): the document scope (playback, device, tables, channels, render
 * settings, clipping, comments) lives in the scene Y.Doc; UI handlers write through the typed
 * writers with this user's origin and the renderer is a projection of the validated document.
 * Presence (pointer, camera, a drag in progress) goes to Awareness; the quality preset, the
 * camera when not following and the test overrides are session-local.
 */
import * as THREE from 'three';
import { TransformControls } from 'three/addons/controls/TransformControls.js';
import { createViewer } from './viewer.ts';
import { fetchSource } from './fetchSource.ts';
import { startResidency, type Residency } from './residency.ts';
import { checkbox, el, range, section, select } from './ui/dom.ts';
import { createEcgStrip } from './ui/ecgStrip.ts';
import { createOccluderPanel } from './ui/occluderPanel.ts';
import { createCaliper } from './ui/caliper.ts';
import { pickSurface } from '../shared/render/cpuRaycast.ts';
import { referenceScene, snapshot } from './referenceView.ts';

import type { V3 } from '../shared/occluder/sdf.ts';
import { createLutEditor, type LutEditor } from './ui/lutEditor.ts';
import { openStudy, type Study } from '../shared/study/reader.ts';
import { StudyError } from '../shared/study/schema.ts';
import {
  buildLutRows,
  DEFAULT_LUTS,
  lutPresetNames,
  presetPoints,
  type LutChoice,
  type LutPoint,
} from '../shared/render/lut.ts';
import { channelDef, TEXEL } from '../shared/study/channels.ts';
import { gridBounds } from '../shared/render/volumeGeometry.ts';
import {
  CHANNEL_IDS,
  defaultVolumeConfig,
  MAX_CLIP_PLANES,
  QUALITY_PRESETS,
  volumeMaterialParams,
  type ChannelId,
  type QualityPreset,
  type VolumeConfig,
  type OccluderConfig,
} from '../shared/render/volumeParams.ts';
import {
  cycleTime,
  mrPhases,
  phasePosition,
  usPhases,
  type Playback,
  type PhasePair,
} from '../shared/render/playback.ts';
import { occupancyGrid } from '../shared/render/occupancy.ts';
import { createSession, type Transport } from './collab/session.ts';
import { createCollabPanel } from './collab/panel.ts';
import { calibratedWallClock } from './collab/wallClock.ts';
import { attachPersistence, soloKey, type Persistence } from './collab/persistence.ts';
import { parseInvite } from '../shared/scene/invite.ts';
import {
  defaultScene,
  readScene,
  setChannel,
  setClipPlanes,
  setCrop,
  setOccluder,
  setPlayback,
  setRender,
  type CameraPose,
  type SceneState,
} from '../shared/scene/sceneDoc.ts';
import { occluderPatch, projectScene } from '../shared/scene/project.ts';
import { readPresence } from '../shared/scene/presence.ts';
import { changedRoots } from '../shared/scene/changes.ts';
import type * as Y from 'yjs';
import { axisToQuaternion } from './ui/occluderPanel.ts';
import { createStudyPicker } from './ui/studyPicker.ts';
import { createImportPanel } from './ui/importPanel.ts';
import { filesSource, loadPicked, LOCAL_STUDY } from './folderSource.ts';
import { isDesktopHost } from './collab/persistence.ts';

const $ = <T extends HTMLElement>(id: string) => document.getElementById(id) as T;
const statusEl = $('status');
const errorEl = $('error');
const params = new URLSearchParams(location.search);
const studyUrl = params.get('study') ?? './study/';
const dpr = Number(params.get('dpr') ?? window.devicePixelRatio) || 1;
const transport = (
  ['auto', 'direct', 'relay'].includes(params.get('transport') ?? '')
    ? params.get('transport')
    : 'auto'
) as Transport;
/** Default signaling server for a new session (an invite names its own). */
const defaultSignal = params.get('signal') ?? 'ws://127.0.0.1:4444';
/** Tests and the sync bench: a deliberately wrong local clock, to show the session clock works. */
const clockSkewMs = Number(params.get('clockSkewMs') ?? 0) || 0;
/** ICE servers: none by default (host candidates: same site or VPN); a TURN/STUN URL if given. */
const iceServers: RTCIceServer[] = params.getAll('ice').map((urls) => ({ urls }));
const wallNow = calibratedWallClock();

/** What the Study section shows for a URL: the demo, or the study folder's name. */
const studyLabel = (url: string) =>
  url === './study/'
    ? 'Demo phantom'
    : decodeURIComponent(url.replace(/\/+$/, '').split('/').pop() ?? url);
const setStatus = (text: string) => (statusEl.textContent = text);
function showError(message: string) {
  errorEl.hidden = false;
  errorEl.textContent = message;
  setStatus('Error');
  probe.error = message;
}

/** Read-only probe for end-to-end tests and diagnostics; holds no patient data. */
const probe = {
  ready: false,
  allResident: false,
  frame: 0,
  error: null as string | null,
  mr: { k0: 0, k1: 0, frac: 0 } as PhasePair,
  us: null as PhasePair | null,
  compiledDefines: '',
  uploads: () => ({ bytes: 0, calls: 0 }),
  snapshot: () => null as unknown,
  configure: (_patch: unknown) => undefined as unknown,
  setCamera: (_pose: unknown) => undefined as unknown,
  compileVariants: (_sets: Record<string, string>[]) => [] as { defines: string; log: string }[],
  /** Counts of NaN / ±Inf / out-of-[0, 1] values in a float render of the current view. */
  nonFinite: () => ({ nan: 0, inf: 0, outOfRange: 0, pixels: 0 }),
  /** Float render reduced to counts, for benches: channel sums and per-pixel values. */
  renderFloat: (): Float32Array => new Float32Array(0),
  caliper: () => ({ points: [] as readonly V3[], diameterMm: null as number | null }),
  /** World point → page CSS pixels (tests click on anatomy they know the position of). */
  project: (_p: V3): [number, number] => [0, 0],
  /** Bench: draw n frames synchronously (each finished by a 1-pixel read), ms per frame. */
  timeFrames: (_n: number, _mode: 'static' | 'dynamic' | 'each-phase') => [] as number[],
  /** Bench: play for ms of wall time; frames drawn and bytes uploaded meanwhile. */
  playFor: (_ms: number) => Promise.resolve({ frames: 0, uploadBytes: 0, uploadCalls: 0 }),
  /** Collaboration state: connection, clock, the validated scene, who is here. */
  collab: () => null as unknown,
  /** Sync bench: this window's clock readings at one instant. */
  clocks: () => ({ wall: 0, session: 0, position: 0 }),
  /** Sync bench: write change i (the device's x, mm), returns the update's byte length. */
  benchWrite: (_i: number) => 0,
  /** Sync bench: wall-clock arrival times of remote device-x values. */
  arrivals: () => [] as [number, number][],
  getCamera: () => null as unknown,
  /** The open study: its label, MR phase count and grid dimensions. */
  study: null as { label: string; mrPhases: number; mrDims: readonly number[] } | null,
  /** Local persistence adapters in use: key, kind, refused writes. */
  persistence: () => [] as { key: string; kind: string; errors: string[] }[],
};
(window as unknown as { __atrium: typeof probe }).__atrium = probe;

async function boot() {
  const viewer = createViewer($('viewport'), dpr);
  viewer.on('frame', (id) => (probe.frame = id));
  viewer.on('shaderError', showError);
  probe.uploads = () => ({ bytes: viewer.uploads.bytes, calls: viewer.uploads.calls });
  probe.compileVariants = (sets) => viewer.compileVariants(sets);
  probe.renderFloat = () => viewer.renderFloat();
  probe.timeFrames = (n, mode) => {
    const gl = viewer.renderer.getContext();
    const px = new Uint8Array(4);
    const times: number[] = [];
    const start = currentPosition();
    const draw = () => {
      viewer.renderNow();
      gl.readPixels(0, 0, 1, 1, gl.RGBA, gl.UNSIGNED_BYTE, px);
    };
    for (let i = 0; i < n; i++) {
      // 'dynamic': a new phase every frame, as while beating. 'each-phase': the same phases, but
      // each drawn once untimed first, so the timed frame is a still one of that phase.
      if (mode !== 'static') showPosition((start + (i + 1) * 1.37) % mrTimes.length);
      if (mode === 'each-phase') draw();
      const t0 = performance.now();
      viewer.renderNow();
      gl.readPixels(0, 0, 1, 1, gl.RGBA, gl.UNSIGNED_BYTE, px);
      times.push(performance.now() - t0);
    }
    return times;
  };
  probe.playFor = (ms) =>
    new Promise((done) => {
      const before = { ...probe.uploads() };
      const f0 = probe.frame;
      setPlaying(true);
      setTimeout(() => {
        setPlaying(false);
        const after = probe.uploads();
        done({
          frames: probe.frame - f0,
          uploadBytes: after.bytes - before.bytes,
          uploadCalls: after.calls - before.calls,
        });
      }, ms);
    });
  probe.nonFinite = () => {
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

  // The Study section exists before the study opens, so a study that fails can be replaced.
  const picker = createStudyPicker({ desktop: isDesktopHost() });
  $('panel').append(picker.root);
  // In-app import in a Web Worker (Electron imports from File ▸ Import, on a worker thread).
  // Here from the start, so a study that fails to open can be replaced by an import; moved to
  // the end of the panel once the study's own controls are there.
  const importer = isDesktopHost() ? null : createImportPanel({ open: picker.open });
  if (importer) $('panel').append(importer.root);
  setStatus('Loading study…');
  let study: Study;
  let picked: Awaited<ReturnType<typeof loadPicked>> = null;
  try {
    picked = studyUrl === LOCAL_STUDY ? await loadPicked() : null;
    if (studyUrl === LOCAL_STUDY && !picked) throw new Error('the picked folder is gone');
    study = await openStudy(picked ? filesSource(picked) : fetchSource(studyUrl));
    picker.show(picked ? `Folder: ${picked.label}` : studyLabel(studyUrl));
  } catch (e) {
    showError(`Cannot open study: ${(e as Error).message}`);
    return;
  }
  const m = study.manifest;
  const hasUs = !!m.modalities.us && m.channels.some((c) => c.id === 'us');
  const mrTimes = m.modalities.mr!.phaseTimes;
  probe.study = {
    label: picked ? picked.label : studyLabel(studyUrl),
    mrPhases: mrTimes.length,
    mrDims: m.grids[m.modalities.mr!.grid]!.dims,
  };
  const usTimes = m.modalities.us?.phaseTimes ?? [];

  // ---- state: the document scope is a projection of the scene document ----
  const session = createSession({ transport, iceServers, localNow: () => wallNow() + clockSkewMs });
  const doc = session.doc;
  const me = session.origin;
  // The device starts at the centre of the MR volume, its axis along +x (patient left: roughly
  // right atrium → left atrium); the user moves it onto the defect.
  const home = () => ({
    position: gridBounds(m.grids[m.modalities.mr!.grid]!).center as V3,
    axis: [1, 0, 0] as V3,
  });
  /** What the document does not hold yet comes from the study. */
  const base: SceneState = defaultScene();
  base.playback.bpm = Math.min(250, Math.max(20, m.heartRateBpm));
  base.occluder.position = [...home().position];
  base.occluder.rotation = axisToQuaternion(home().axis);
  if (!hasUs) base.channels.us.visible = false;
  let scene: SceneState = readScene(doc, base).state;
  let quarantined = 0;
  const config: VolumeConfig = defaultVolumeConfig();
  const luts: LutChoice = { ...DEFAULT_LUTS };
  const playback: Playback = { ...scene.playback };
  let quality: QualityPreset = 'standard';
  /** Edited tables from the document (control points per channel). */
  let customLuts: Partial<Record<ChannelId, LutPoint[]>> = {};
  /** Test/bench override: an explicit step. */
  let stepOverrideMm: number | null = null;
  let interacting = false;
  let residency: Residency | undefined;
  let firstShown = false;

  const minSpacing = () => Math.min(...m.grids[m.modalities.mr!.grid]!.spacing);
  const points = (id: ChannelId) => customLuts[id] ?? presetPoints(id, luts[id]);
  const lutRows = () =>
    buildLutRows({
      mr: points('mr'),
      us: points('us'),
      laa: points('laa'),
      myo: points('myo'),
      rav: points('rav'),
    });
  let lutRgba = lutRows();

  function applyConfig() {
    config.stepMm =
      stepOverrideMm ??
      QUALITY_PRESETS[interacting ? 'interactive' : quality].stepVoxels * minSpacing();
    const p = volumeMaterialParams(config, { hasUltrasound: hasUs });
    viewer.setParams(p);
    probe.compiledDefines = Object.keys(p.defines).sort().join(' ');
    refreshOccupancy();
  }
  // The occupancy grid depends on the tables, on which channels are on, and on the value ranges
  // of the phases loaded so far: rebuild (and re-upload) it only when one of those changed,
  // not on every slider move or drag.
  let lutVersion = 0;
  let occupancyKey = '';
  function refreshOccupancy(rangesGrew = false) {
    if (!residency) return;
    const key = `${lutVersion}|${CHANNEL_IDS.map((id) => (config.channels[id].visible && config.channels[id].blend > 0 ? 1 : 0)).join('')}`;
    if (!rangesGrew && key === occupancyKey) return;
    occupancyKey = key;
    viewer.setOccupancy(
      occupancyGrid(residency.mrRanges, residency.usRanges, lutRgba, config.channels),
    );
  }
  function applyLuts() {
    lutRgba = lutRows();
    lutVersion++;
    viewer.setLutRows(lutRgba);
    refreshOccupancy(); // the occupancy grid follows the lookup tables
  }

  const ecg = createEcgStrip(m.ecg?.samplesMv);
  let phaseInput: HTMLInputElement;
  let phaseLabel: HTMLOutputElement;
  function showPosition(pos: number) {
    const mr = mrPhases(pos, mrTimes.length, playback.mode, config.temporalInterpolation);
    const t = cycleTime(mr, mrTimes);
    const us = hasUs ? usPhases(t, usTimes, config.temporalInterpolation) : null;
    viewer.setFrame(mr, us);
    probe.mr = mr;
    probe.us = us;
    ecg.setPhase(t);
    if (!playback.playing) phaseInput.value = String(mr.k0);
    phaseLabel.textContent = `${mr.k0 + 1} / ${mrTimes.length} · ${Math.round(t * 100)} % R-R`;
  }
  /** The session clock: every peer computes the same phase from the playback record. */
  const now = () => session.clock.now();
  const currentPosition = () => phasePosition(playback, now(), mrTimes.length);
  const writePlayback = (patch: Partial<Playback>) => setPlayback(doc, patch, me);
  function setPlaying(on: boolean) {
    const pos = currentPosition();
    writePlayback({ playing: on, phaseAtAnchor: on ? pos : Math.floor(pos), anchorTime: now() });
  }
  /** Project the playback record: the button, the animator, the phase shown. */
  let animating = false;
  function applyPlayback() {
    const on = playback.playing && firstShown;
    playButton.textContent = playback.playing ? 'Pause' : 'Play';
    playButton.setAttribute('aria-pressed', String(playback.playing));
    bpm.value = String(playback.bpm);
    if (on !== animating) viewer.setAnimator(on ? () => showPosition(currentPosition()) : null);
    animating = on;
    if (!on && firstShown) showPosition(playback.phaseAtAnchor);
  }
  function stepPhase(delta: number) {
    const n = mrTimes.length;
    const k = Math.floor(playback.playing ? currentPosition() : playback.phaseAtAnchor);
    writePlayback({
      playing: false,
      phaseAtAnchor: (((k + delta) % n) + n) % n,
      anchorTime: now(),
    });
  }

  // ---- panel ----
  const panel = $('panel');
  const editors: Partial<Record<ChannelId, LutEditor>> = {};
  /** Refresh the controls from the projected state (after a remote change or an undo). */
  const refreshers: (() => void)[] = [];
  /**
   * A slider drag previews locally and commits to the document at a low rate (a throttle: the
   * first change at once, then at most one per interval, the last one always) and on release,
   * so a drag is a handful of document writes, not one per input event; a click commits at once.
   */
  const commits = new Map<string, { fn: () => void; timer: ReturnType<typeof setTimeout> }>();
  const lastCommit = new Map<string, number>();
  function commitSoon(key: string, fn: () => void, ms = 250) {
    const c = commits.get(key);
    if (c) return void (c.fn = fn);
    const wait = (lastCommit.get(key) ?? -Infinity) + ms - performance.now();
    if (wait <= 0) {
      lastCommit.set(key, performance.now());
      return fn();
    }
    commits.set(key, {
      fn,
      timer: setTimeout(() => {
        const x = commits.get(key);
        commits.delete(key);
        lastCommit.set(key, performance.now());
        x?.fn();
      }, wait),
    });
  }
  function commitNow(key: string, fn: () => void) {
    const c = commits.get(key);
    if (c) clearTimeout(c.timer);
    commits.delete(key);
    lastCommit.set(key, performance.now());
    fn();
  }
  /** Write what is pending now (before another writer touches the same fields). */
  function flushCommits() {
    for (const [key, c] of [...commits]) commitNow(key, c.fn);
  }
  const slider = (
    key: string,
    label: string,
    min: number,
    max: number,
    step: number,
    get: () => number,
    preview: (v: number) => void,
    commit: (v: number) => void,
  ) => {
    const r = range(label, min, max, step, get(), (v) => {
      preview(v);
      applyConfig();
      commitSoon(key, () => commit(v));
    });
    r.input.addEventListener('change', () => commitNow(key, () => commit(Number(r.input.value))));
    refreshers.push(() => {
      if (!commits.has(key)) r.input.value = String(get());
    });
    return r;
  };
  const channelSections = CHANNEL_IDS.filter((id) => id !== 'us' || hasUs).map((id) => {
    const s = () => config.channels[id];
    const name = channelDef(id).name;
    const write = (patch: Parameters<typeof setChannel>[2]) => setChannel(doc, id, patch, me);
    const editor = createLutEditor(name, (pts) => write({ points: pts }));
    editor.setPoints(points(id));
    editors[id] = editor;
    const show = checkbox(`Show ${name}`, s().visible, (v) => write({ visible: v }));
    const table = select(`${name} lookup table`, lutPresetNames(id), luts[id], (v) =>
      // A preset replaces the edited table.
      write({ lut: v, points: null }),
    );
    let shownPoints = '';
    refreshers.push(() => {
      show.input.checked = s().visible;
      table.input.value = luts[id];
      const key = JSON.stringify(points(id));
      if (key !== shownPoints) editor.setPoints(points(id));
      shownPoints = key;
    });
    return el(
      'fieldset',
      {},
      el('legend', {}, name),
      show.root,
      table.root,
      editor.root,
      slider(
        `${id}.blend`,
        `${name} blend`,
        0,
        1,
        0.05,
        () => s().blend,
        (v) => (s().blend = v),
        (v) => write({ blend: v }),
      ).root,
      slider(
        `${id}.brightness`,
        `${name} brightness`,
        0,
        4,
        0.05,
        () => s().brightness,
        (v) => (s().brightness = v),
        (v) => write({ brightness: v }),
      ).root,
    );
  });
  panel.append(section('Channels', ...channelSections));
  panel.append(
    section(
      'Rendering',
      select(
        'Quality',
        Object.keys(QUALITY_PRESETS),
        quality,
        (v) => ((quality = v as QualityPreset), applyConfig()),
      ).root,
      ...(['shading', 'jitter', 'skipping'] as const).map((k) => {
        const label = {
          shading: 'Shading',
          jitter: 'Jittered ray start',
          skipping: 'Empty-space skipping',
        }[k];
        const c = checkbox(label, config[k], (v) => setRender(doc, { [k]: v }, me));
        refreshers.push(() => (c.input.checked = config[k]));
        return c.root;
      }),
      el('button', { type: 'button', id: 'reset-view' }, 'Reset view'),
    ),
  );
  // A crop box with min > max on some axis is empty: the writer keeps min ≤ max.
  const writeCrop = () => {
    const min = config.crop.min.map((v, i) => Math.min(v, config.crop.max[i]!)) as V3;
    const crop = { min, max: [...config.crop.max] as V3 };
    commitNow('crop', () => setCrop(doc, crop, me));
  };
  const cropInputs = (['x', 'y', 'z'] as const).flatMap((axis, a) => [
    slider(
      'crop',
      `Crop ${axis} min`,
      0,
      1,
      0.01,
      () => config.crop.min[a]!,
      (v) => (config.crop.min[a] = v),
      writeCrop,
    ).root,
    slider(
      'crop',
      `Crop ${axis} max`,
      0,
      1,
      0.01,
      () => config.crop.max[a]!,
      (v) => (config.crop.max[a] = v),
      writeCrop,
    ).root,
  ]);
  const clipCount = el('output', {}, '0 planes');
  refreshers.push(() => (clipCount.textContent = `${config.clipPlanes.length} planes`));
  const clipOffset = range('Clip offset (mm)', -100, 100, 1, 0, (v) => {
    const planes = config.clipPlanes;
    const last = planes.at(-1);
    if (!last) return;
    const target = viewer.controls.target;
    last[3] = -(last[0] * target.x + last[1] * target.y + last[2] * target.z) + v;
    applyConfig();
    const copy = planes.map((q) => [...q] as [number, number, number, number]);
    commitSoon('clip', () => setClipPlanes(doc, copy, me));
  });
  clipOffset.input.addEventListener('change', () => {
    const planes = config.clipPlanes.map((q) => [...q] as [number, number, number, number]);
    commitNow('clip', () => setClipPlanes(doc, planes, me));
  });
  const addClip = el('button', { type: 'button' }, 'Add clip plane facing the view');
  addClip.addEventListener('click', () => {
    if (config.clipPlanes.length >= MAX_CLIP_PLANES) return;
    // Keep the half-space away from the viewer, through the orbit target.
    const n = new THREE.Vector3()
      .subVectors(viewer.controls.target, viewer.camera.position)
      .normalize();
    const t = viewer.controls.target;
    clipOffset.input.value = '0';
    setClipPlanes(doc, [...config.clipPlanes, [n.x, n.y, n.z, -n.dot(t)]], me);
  });
  const clearClip = el('button', { type: 'button' }, 'Remove clip planes');
  clearClip.addEventListener('click', () => setClipPlanes(doc, [], me));
  panel.append(section('Clipping', addClip, clearClip, clipCount, clipOffset.root, ...cropInputs));
  projectScene(scene, config, DEFAULT_LUTS);
  // The gizmo: three.js TransformControls on an anchor that mirrors the device pose.
  const anchor = new THREE.Object3D();
  viewer.scene.add(anchor);
  const gizmo = new TransformControls(viewer.camera, viewer.renderer.domElement);
  gizmo.attach(anchor);
  gizmo.setSize(0.8);
  const gizmoHelper = gizmo.getHelper();
  viewer.scene.add(gizmoHelper);
  const showGizmo = (on: boolean) => {
    anchor.position.fromArray(config.occluder.pose.position);
    anchor.quaternion.fromArray(config.occluder.pose.rotation);
    gizmoHelper.visible = on && config.occluder.visible;
    gizmo.enabled = gizmoHelper.visible;
    viewer.requestRender();
  };
  // A drag goes to awareness while it lasts (others see the device move) and commits to the
  // document on release.
  gizmo.addEventListener('dragging-changed', (e) => {
    const dragging = (e as unknown as { value: boolean }).value;
    viewer.controls.enabled = !dragging;
    if (!dragging) {
      session.awareness.setLocalStateField('drag', null);
      setOccluder(doc, occluderPatch(config.occluder), me);
    }
  });
  gizmo.addEventListener('change', () => viewer.requestRender());
  gizmo.addEventListener('objectChange', () => {
    config.occluder.pose.position = anchor.position.toArray() as V3;
    config.occluder.pose.rotation = anchor.quaternion.toArray() as [number, number, number, number];
    session.awareness.setLocalStateField('drag', {
      position: config.occluder.pose.position,
      rotation: config.occluder.pose.rotation,
    });
    occluderPanel.sync();
    applyConfig();
  });
  // The panel edits a draft of the device (config.occluder) and commits it: at once for buttons
  // and fields, at a low rate while a slider moves.
  const occluderPanel = createOccluderPanel(
    config.occluder,
    home,
    () => {
      applyConfig();
      if (gizmoHelper.visible && !gizmo.dragging) showGizmo(true);
      const patch = occluderPatch(config.occluder);
      commitSoon('occluder', () => setOccluder(doc, patch, me), 120);
    },
    showGizmo,
  );
  refreshers.push(() => {
    occluderPanel.sync();
    if (gizmoHelper.visible && !gizmo.dragging) showGizmo(true);
  });
  showGizmo(false);
  const gizmoMode = select('Gizmo mode', ['translate', 'rotate'], 'translate', (v) =>
    gizmo.setMode(v as 'translate' | 'rotate'),
  );
  occluderPanel.root.append(gizmoMode.root);
  panel.append(occluderPanel.root);
  const caliper = createCaliper($('viewport'), (size) =>
    setOccluder(doc, { waistMm: size.waistDiameterMm }, me),
  );
  panel.append(caliper.root);
  viewer.on('frame', () =>
    caliper.layout((p) => {
      const v = new THREE.Vector3(...p).project(viewer.camera);
      if (v.z < -1 || v.z > 1) return null;
      const c = viewer.renderer.domElement;
      return [((v.x + 1) / 2) * c.clientWidth, ((1 - v.y) / 2) * c.clientHeight];
    }),
  );
  viewer.renderer.domElement.addEventListener('click', (e) => {
    if (gizmo.dragging || (gizmoHelper.visible && gizmo.axis !== null)) return; // a gizmo handle, not a pick
    const rect = viewer.renderer.domElement.getBoundingClientRect();
    if (caliper.active && residency) {
      const ratio = viewer.renderer.getContext().drawingBufferWidth / rect.width;
      const x = Math.floor((e.clientX - rect.left) * ratio);
      const y = Math.floor((rect.bottom - e.clientY) * ratio);
      const hit = pickSurface(sceneNow(), x, y);
      caliper.add(hit ? [hit.point[0], hit.point[1], hit.point[2]] : null);
      viewer.requestRender();
      return;
    }
    const ndc = new THREE.Vector2(
      ((e.clientX - rect.left) / rect.width) * 2 - 1,
      -((e.clientY - rect.top) / rect.height) * 2 + 1,
    );
    const ray = new THREE.Raycaster();
    ray.setFromCamera(ndc, viewer.camera);
    if (!occluderPanel.pick(ray.ray.origin.toArray() as V3, ray.ray.direction.toArray() as V3))
      lastPick = pickAt(e.clientX, e.clientY) ?? lastPick; // the anchor of the next comment
  });

  // ---- playback bar ----
  const bar = $('playback');
  const playButton = el('button', { type: 'button', 'aria-pressed': 'false' }, 'Play');
  playButton.addEventListener('click', () => setPlaying(!playback.playing));
  const bpm = el('input', {
    type: 'number',
    min: '20',
    max: '250',
    step: '1',
    value: String(playback.bpm),
  });
  bpm.addEventListener('change', () => {
    const v = Number(bpm.value);
    if (!Number.isFinite(v) || v < 20 || v > 250) return void (bpm.value = String(playback.bpm));
    writePlayback({ phaseAtAnchor: currentPosition(), anchorTime: now(), bpm: v });
  });
  phaseInput = el('input', {
    type: 'range',
    min: '0',
    max: String(mrTimes.length - 1),
    step: '1',
    value: '0',
  });
  phaseInput.addEventListener('input', () =>
    writePlayback({ playing: false, phaseAtAnchor: Number(phaseInput.value), anchorTime: now() }),
  );
  phaseLabel = el('output', {}, '–');
  const modeSelect = select('Playback mode', ['cyclic', 'pingpong'], playback.mode, (v) =>
    writePlayback({
      phaseAtAnchor: currentPosition(),
      anchorTime: now(),
      mode: v as Playback['mode'],
    }),
  );
  const interpolate = checkbox('Interpolate phases', config.temporalInterpolation, (v) =>
    setRender(doc, { interpolation: v }, me),
  );
  refreshers.push(() => {
    modeSelect.input.value = playback.mode;
    interpolate.input.checked = config.temporalInterpolation;
  });
  bar.append(
    playButton,
    el('label', {}, 'Heart rate (bpm)', bpm),
    el('label', {}, 'Phase', phaseInput),
    phaseLabel,
    modeSelect.root,
    interpolate.root,
    ecg.root,
  );

  document.addEventListener('keydown', (e) => {
    const t = e.target as HTMLElement;
    if (t.closest('input, select, textarea, button')) return;
    const cam = viewer.camera;
    const right = new THREE.Vector3().setFromMatrixColumn(cam.matrixWorld, 0).toArray() as V3;
    const up = new THREE.Vector3().setFromMatrixColumn(cam.matrixWorld, 1).toArray() as V3;
    const forward = new THREE.Vector3()
      .setFromMatrixColumn(cam.matrixWorld, 2)
      .negate()
      .toArray() as V3;
    if (occluderPanel.key(e, right, up, forward)) {
      e.preventDefault();
      return;
    }
    const mod = e.ctrlKey || e.metaKey;
    if (mod && (e.key === 'z' || e.key === 'Z' || e.key === 'y')) {
      e.preventDefault();
      if (e.key === 'y' || e.shiftKey) session.undo.redo();
      else session.undo.undo();
    } else if (e.key === ' ') {
      e.preventDefault();
      setPlaying(!playback.playing);
    } else if (e.key === 'ArrowRight') stepPhase(1);
    else if (e.key === 'ArrowLeft') stepPhase(-1);
  });
  $('reset-view').addEventListener('click', () => viewer.resetView());
  viewer.on('interaction', (active) => {
    interacting = active; // a cheaper preset while dragging, refined when idle
    applyConfig();
  });

  // ---- the projection: document → renderer and controls ----
  let lutKey = '';
  let projectedKey = '';
  let dragKey = '';
  /** The remote drag in progress, if any (the first by client id). */
  function remoteDrag() {
    let drag: NonNullable<ReturnType<typeof readPresence>>['drag'] = null;
    [...session.awareness.getStates().entries()]
      .sort((x, y) => x[0] - y[0])
      .forEach(([id, st]) => {
        const d = id === doc.clientID ? null : readPresence(st)?.drag;
        if (d && !drag) drag = d;
      });
    return drag as NonNullable<ReturnType<typeof readPresence>>['drag'];
  }
  function project() {
    // A value that fails validation keeps the last valid one (it is never applied).
    const r = readScene(doc, scene);
    scene = r.state;
    const pr = projectScene(scene, config, DEFAULT_LUTS);
    // A colleague's drag in progress shows live (the document gets it on release).
    const drag = remoteDrag();
    if (drag) {
      config.occluder.pose.position = [...drag.position];
      config.occluder.pose.rotation = [...drag.rotation];
    }
    // Comments and presence do not change the image: skip the render work when nothing that
    // does has changed.
    const { comments: _comments, occluder, ...rendered } = scene;
    // A hidden device changes nothing on screen (its pose and size reach the config above).
    const seen = occluder.visible ? occluder : null;
    const key = JSON.stringify([rendered, seen, drag, r.quarantined.length]);
    if (key === projectedKey && firstShown) {
      for (const f of refreshers) f();
      return;
    }
    projectedKey = key;
    quarantined = r.quarantined.length + pr.rejected.length;
    const tablesKey = JSON.stringify([pr.luts, pr.customLuts]);
    Object.assign(luts, pr.luts);
    customLuts = pr.customLuts;
    const pb = scene.playback;
    const playbackChanged = (Object.keys(pb) as (keyof Playback)[]).some(
      (k) => pb[k] !== playback[k],
    );
    Object.assign(playback, pb);
    if (tablesKey !== lutKey) {
      lutKey = tablesKey;
      if (firstShown) applyLuts();
      else lutRgba = lutRows();
    }
    applyConfig();
    if (playbackChanged || !firstShown) applyPlayback();
    else if (!playback.playing && firstShown) showPosition(currentPosition());
    for (const f of refreshers) f();
  }
  // Comments never change the image: a transaction that touched only them is not projected.
  // The projection runs in a microtask: after the providers have sent the update (they listen
  // to 'update', which follows this event), and once for a burst of transactions.
  let projectionQueued = false;
  doc.on('afterTransaction', (tr: Y.Transaction) => {
    const roots = changedRoots(doc, tr);
    if (!roots.size || (roots.size === 1 && roots.has('comments')) || projectionQueued) return;
    projectionQueued = true;
    queueMicrotask(() => {
      projectionQueued = false;
      project();
    });
  });
  // Presence changes reach the renderer only through a colleague's drag.
  session.awareness.on('change', () => {
    const k = JSON.stringify(remoteDrag());
    if (k !== dragKey) {
      dragKey = k;
      project();
    }
  });

  // ---- collaboration: session, presence, comments ----
  let lastPick: V3 | null = null;
  const cameraPose = (): CameraPose => ({
    position: viewer.camera.position.toArray() as V3,
    target: viewer.controls.target.toArray() as V3,
    up: viewer.camera.up.toArray() as V3,
    fov: viewer.camera.fov,
  });
  const applyCamera = (c: CameraPose) => {
    viewer.camera.position.fromArray(c.position);
    viewer.camera.up.fromArray(c.up);
    viewer.camera.fov = c.fov;
    viewer.camera.updateProjectionMatrix();
    viewer.controls.target.fromArray(c.target);
    viewer.controls.update();
    viewer.requestRender();
  };
  const toViewport = (p: V3): [number, number] | null => {
    viewer.camera.updateMatrixWorld();
    const v = new THREE.Vector3(...p).project(viewer.camera);
    if (v.z < -1 || v.z > 1) return null;
    const c = viewer.renderer.domElement;
    return [((v.x + 1) / 2) * c.clientWidth, ((1 - v.y) / 2) * c.clientHeight];
  };
  const collab = createCollabPanel({
    session,
    signal: defaultSignal,
    viewport: $('viewport'),
    camera: cameraPose,
    setCamera: applyCamera,
    project: toViewport,
    phase: () => (playback.playing ? currentPosition() : playback.phaseAtAnchor),
    showPhase: (phase) =>
      writePlayback({ playing: false, phaseAtAnchor: Math.floor(phase), anchorTime: now() }),
    anchor: () => lastPick,
    quarantined: () => quarantined,
  });
  panel.prepend(collab.root);
  panel.append(collab.comments);
  if (importer) panel.append(importer.root); // a rare action: last
  viewer.on('frame', () => collab.layout());
  viewer.controls.addEventListener('start', () => collab.cameraMovedByUser());
  let cameraTimer: ReturnType<typeof setTimeout> | undefined;
  viewer.controls.addEventListener('change', () => {
    if (cameraTimer) return;
    cameraTimer = setTimeout(() => {
      cameraTimer = undefined;
      collab.publishCamera();
    }, 50);
  });
  /** The anatomy under a page point (CPU twin of the shader), or null. */
  const pickAt = (clientX: number, clientY: number): V3 | null => {
    if (!firstShown) return null;
    const rect = viewer.renderer.domElement.getBoundingClientRect();
    const ratio = viewer.renderer.getContext().drawingBufferWidth / rect.width;
    const hit = pickSurface(
      sceneNow(),
      Math.floor((clientX - rect.left) * ratio),
      Math.floor((rect.bottom - clientY) * ratio),
    );
    return hit ? [hit.point[0], hit.point[1], hit.point[2]] : null;
  };
  let pointerTimer: ReturnType<typeof setTimeout> | undefined;
  let pointerAt: [number, number] | null = null;
  const canvas = viewer.renderer.domElement;
  canvas.addEventListener('pointermove', (e) => {
    pointerAt = [e.clientX, e.clientY];
    if (pointerTimer || e.buttons) return;
    pointerTimer = setTimeout(() => {
      pointerTimer = undefined;
      if (pointerAt) collab.publishPointer(pickAt(...pointerAt));
    }, 60);
  });
  canvas.addEventListener('pointerleave', () => {
    pointerAt = null;
    collab.publishPointer(null);
  });
  project();
  // An invite in the fragment (never sent to any server) joins its room while the study loads.
  const joinFromFragment = () => {
    try {
      const invite = parseInvite(location.hash);
      if (invite && invite.room !== session.status().invite?.room) session.join(invite);
    } catch (e) {
      collab.notice((e as Error).message);
    }
  };
  // Local persistence (SQLite through main in Electron, IndexedDB in the browser), per room;
  // a study reviewed alone persists under a local key. Edits are stored at once, offline too.
  const persisted = new Map<string, Persistence>();
  // `?persist=0`: the sync bench separates the cost of local persistence from the protocol's.
  const persist = (key: string) => {
    if (params.get('persist') !== '0' && !persisted.has(key))
      persisted.set(key, attachPersistence(doc, key));
  };
  let inviteRoom: string | null = null;
  try {
    inviteRoom = parseInvite(location.hash)?.room ?? null;
  } catch {
    /* reported by joinFromFragment */
  }
  persist(inviteRoom ?? soloKey(studyUrl, study.order[0]?.sha256 ?? ''));
  session.on(() => {
    const room = session.status().invite?.room;
    if (room) persist(room);
  });
  probe.persistence = () =>
    [...persisted.entries()].map(([key, p]) => ({ key, kind: p.kind, errors: [...p.errors] }));
  joinFromFragment();
  window.addEventListener('hashchange', joinFromFragment);

  // ---- data ----
  const { residency: res, done } = startResidency(study, viewer.renderer, {
    onPhase(_kind, _phase, loaded, total) {
      setStatus(
        loaded < total
          ? `Loading phases… ${loaded}/${total} volumes resident`
          : `${mrTimes.length} MR phases${hasUs ? ` + ${usTimes.length} ultrasound volumes` : ''} resident · ${playback.bpm} bpm`,
      );
      if (!firstShown && res.mr[0] && (!hasUs || res.us[0])) {
        firstShown = true;
        for (const [id, ed] of Object.entries(editors))
          ed.setHistogram(histogram(res, id as ChannelId));
        viewer.setResidency(res);
        applyConfig();
        applyLuts();
        applyPlayback();
        showPosition(currentPosition());
        viewer.renderNow();
        probe.ready = true;
      } else if (firstShown) {
        refreshOccupancy(true);
      }
    },
  });
  residency = res;

  /** What is on screen now, for the CPU reference (picking, tests). */
  const shown = () => ({
    mr: probe.mr,
    us: probe.us,
    lut: lutRgba,
    params: volumeMaterialParams(config, { hasUltrasound: hasUs }),
  });
  const sceneNow = () => referenceScene(viewer, res, shown());
  probe.caliper = () => ({ points: caliper.points, diameterMm: caliper.diameterMm });
  probe.project = (p) => {
    viewer.camera.updateMatrixWorld();
    const v = new THREE.Vector3(...p).project(viewer.camera);
    const r = viewer.renderer.domElement.getBoundingClientRect();
    return [r.left + ((v.x + 1) / 2) * r.width, r.top + ((1 - v.y) / 2) * r.height];
  };
  probe.snapshot = () => snapshot(viewer, res, shown());
  /**
   * Tests and benches: document-scope fields go through the writers (as the UI's do), the rest
   * (step, quality, device tracing limits, instrumentation) is session-local.
   */
  probe.configure = (patch) => {
    const p = patch as Partial<VolumeConfig> & {
      quality?: QualityPreset;
      luts?: Partial<LutChoice>;
      lutPoints?: Partial<Record<ChannelId, LutPoint[] | null>>;
      stepMm?: number | null;
      position?: number;
    };
    const {
      quality: q,
      luts: l,
      lutPoints,
      stepMm,
      position,
      occluder,
      channels,
      shading,
      jitter,
      skipping,
      temporalInterpolation,
      clipPlanes,
      crop,
      ...sessionLocal
    } = p;
    flushCommits();
    Object.assign(config, sessionLocal);
    if (q) quality = q;
    if (stepMm !== undefined) stepOverrideMm = stepMm;
    doc.transact(() => {
      for (const [id, c] of Object.entries(channels ?? {}))
        setChannel(doc, id as ChannelId, c as Partial<SceneState['channels']['mr']>, me);
      const render = { shading, jitter, skipping, interpolation: temporalInterpolation };
      const defined = Object.fromEntries(Object.entries(render).filter(([, v]) => v !== undefined));
      if (Object.keys(defined).length) setRender(doc, defined, me);
      if (clipPlanes) setClipPlanes(doc, clipPlanes, me);
      if (crop) setCrop(doc, crop, me);
      for (const [id, name] of Object.entries(l ?? {}))
        setChannel(doc, id as ChannelId, { lut: name }, me);
      for (const [id, pts] of Object.entries(lutPoints ?? {}))
        setChannel(doc, id as ChannelId, { points: pts ?? null }, me);
      if (occluder) {
        const { pose, shape, visible, opacity, ...local } = occluder as Partial<OccluderConfig>;
        Object.assign(config.occluder, local);
        const { size, cableAttached, ...shapeLocal } = shape ?? {};
        Object.assign(config.occluder.shape, shapeLocal);
        setOccluder(
          doc,
          {
            ...(visible !== undefined && { visible }),
            ...(opacity !== undefined && { opacity }),
            ...(pose?.position && { position: pose.position }),
            ...(pose?.rotation && { rotation: pose.rotation }),
            ...(pose?.scale !== undefined && { scale: pose.scale }),
            ...(size && { waistMm: size.waistDiameterMm }),
            ...(cableAttached !== undefined && { cableAttached }),
          },
          me,
        );
      }
      if (position !== undefined) writePlayback({ playing: false, phaseAtAnchor: position });
    }, me);
    project();
    applyConfig(); // the session-local fields
    occluderPanel.sync();
    if (position !== undefined) showPosition(position);
    return probe.compiledDefines;
  };
  probe.collab = () => ({
    clientId: doc.clientID,
    status: session.status(),
    clock: {
      status: session.clock.status,
      offsetMs: session.clock.offsetMs,
      rttMs: session.clock.rttMs,
      reference: session.clock.reference,
      samples: session.clock.samples,
    },
    scene: { ...scene, comments: readScene(doc, scene).state.comments },
    quarantined,
    following: collab.following,
    participants: [...session.awareness.getStates().entries()]
      .map(([id, st]) => ({ id, presence: readPresence(st) }))
      .filter((x) => x.presence),
    camera: cameraPose(),
    devicePosition: config.occluder.pose.position,
    lastPick,
  });
  probe.getCamera = cameraPose;
  probe.clocks = () => ({ wall: wallNow(), session: now(), position: currentPosition() });
  // Recorded only once a bench asked for them (the first call starts recording).
  const arrivals: [number, number][] = [];
  let recording = false;
  doc.on('update', (_u: Uint8Array, origin: unknown) => {
    if (!recording || origin === me) return;
    const pose = doc.getMap('occluder').get('pose');
    if (Array.isArray(pose)) arrivals.push([pose[0] as number, wallNow()]);
  });
  probe.arrivals = () => {
    recording = true;
    return arrivals.splice(0);
  };
  probe.benchWrite = (i) => {
    let bytes = 0;
    const onUpdate = (u: Uint8Array) => (bytes += u.length);
    doc.on('update', onUpdate);
    setOccluder(
      doc,
      { position: [i, home().position[1], home().position[2]], rotation: scene.occluder.rotation },
      me,
    );
    doc.off('update', onUpdate);
    return bytes;
  };
  probe.setCamera = (pose) => {
    const { position, target, up, fov, near, far } = pose as {
      position: number[];
      target: number[];
      up?: number[];
      fov?: number;
      near?: number;
      far?: number;
    };
    viewer.camera.position.fromArray(position);
    if (up) viewer.camera.up.fromArray(up);
    if (fov) viewer.camera.fov = fov;
    if (near) viewer.camera.near = near;
    if (far) viewer.camera.far = far;
    viewer.camera.updateProjectionMatrix();
    viewer.controls.target.fromArray(target);
    viewer.controls.update();
    viewer.requestRender();
  };

  await done.catch((e: unknown) =>
    showError(
      e instanceof StudyError
        ? `Cannot load study data: ${e.message}`
        : `Cannot load study data: ${(e as Error).message}`,
    ),
  );
  if (!probe.error) probe.allResident = true;
}

/** 256-bin histogram of a channel at phase 0 (what the user shapes the table over). */
function histogram(r: Residency, id: ChannelId): Uint32Array | null {
  const h = new Uint32Array(256);
  if (channelDef(id).grid === 'us') {
    const d = r.usData[0];
    if (!d) return null;
    for (const v of d) h[v]!++;
    return h;
  }
  const d = r.mrData[0];
  if (!d) return null;
  for (let i = TEXEL[id]; i < d.length; i += 4) h[d[i]!]!++;
  return h;
}

boot().catch((e: unknown) => showError(`Unexpected error: ${(e as Error).message}`));
