/**
 * Renderer entry, shared by the Electron window and the browser build. Opens the study named by
 * ?study=<url> (default: the demo phantom served at ./study/), shows phase 0 as soon as it is
 * resident, streams the other phases in, and plays the heart at the study's heart rate.
 * State is session-local here; the collaboration issue moves the document scope into a Y.Doc.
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
import { pickSurface, type ReferenceScene } from '../shared/render/cpuRaycast.ts';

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
import { gridBounds, worldToTex } from '../shared/render/volumeGeometry.ts';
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

const $ = <T extends HTMLElement>(id: string) => document.getElementById(id) as T;
const statusEl = $('status');
const errorEl = $('error');
const params = new URLSearchParams(location.search);
const studyUrl = params.get('study') ?? './study/';
const dpr = Number(params.get('dpr') ?? window.devicePixelRatio) || 1;

const setStatus = (text: string) => (statusEl.textContent = text);
function showError(message: string) {
  errorEl.hidden = false;
  errorEl.textContent = message;
  setStatus('Error');
  probe.error = message;
}

const CHANNEL_NAMES: Record<ChannelId, string> = {
  mr: 'MR',
  us: 'Ultrasound',
  laa: 'Left atrium + aorta',
  myo: 'LV myocardium',
  rav: 'Right atrium + ventricle',
};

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

  setStatus('Loading study…');
  let study: Study;
  try {
    study = await openStudy(fetchSource(studyUrl));
  } catch (e) {
    showError(`Cannot open study: ${(e as Error).message}`);
    return;
  }
  const m = study.manifest;
  const hasUs = !!m.modalities.us && m.channels.some((c) => c.id === 'us');
  const mrTimes = m.modalities.mr!.phaseTimes;
  const usTimes = m.modalities.us?.phaseTimes ?? [];

  // ---- state (session scope for now) ----
  const config: VolumeConfig = defaultVolumeConfig();
  if (!hasUs) config.channels.us.visible = false;
  const luts: LutChoice = { ...DEFAULT_LUTS };
  const playback: Playback = {
    playing: false,
    bpm: m.heartRateBpm,
    phaseAtAnchor: 0,
    anchorTime: 0,
    mode: 'cyclic',
  };
  let quality: QualityPreset = 'standard';
  /** Test/bench overrides: explicit control points per channel and an explicit step. */
  const customLuts: Partial<Record<ChannelId, LutPoint[]>> = {};
  let stepOverrideMm: number | null = null;
  let interacting = false;
  let residency: Residency | undefined;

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
  const now = () => performance.now();
  const currentPosition = () => phasePosition(playback, now(), mrTimes.length);
  function setPlaying(on: boolean) {
    const pos = currentPosition();
    playback.phaseAtAnchor = on ? pos : Math.floor(pos);
    playback.anchorTime = now();
    playback.playing = on;
    playButton.textContent = on ? 'Pause' : 'Play';
    playButton.setAttribute('aria-pressed', String(on));
    viewer.setAnimator(on ? () => showPosition(currentPosition()) : null);
    if (!on) showPosition(playback.phaseAtAnchor);
  }
  function stepPhase(delta: number) {
    if (playback.playing) setPlaying(false);
    const n = mrTimes.length;
    playback.phaseAtAnchor = (((Math.floor(playback.phaseAtAnchor) + delta) % n) + n) % n;
    showPosition(playback.phaseAtAnchor);
  }

  // ---- panel ----
  const panel = $('panel');
  const editors: Partial<Record<ChannelId, LutEditor>> = {};
  const channelSections = CHANNEL_IDS.filter((id) => id !== 'us' || hasUs).map((id) => {
    const s = config.channels[id];
    const name = CHANNEL_NAMES[id];
    const editor = createLutEditor(name, (pts) => {
      customLuts[id] = pts;
      applyLuts();
    });
    editor.setPoints(points(id));
    editors[id] = editor;
    return el(
      'fieldset',
      {},
      el('legend', {}, name),
      checkbox(`Show ${name}`, s.visible, (v) => ((s.visible = v), applyConfig())).root,
      select(`${name} lookup table`, lutPresetNames(id), luts[id], (v) => {
        luts[id] = v as never;
        delete customLuts[id]; // a preset replaces the edited table
        editor.setPoints(points(id));
        applyLuts();
      }).root,
      editor.root,
      range(`${name} blend`, 0, 1, 0.05, s.blend, (v) => ((s.blend = v), applyConfig())).root,
      range(
        `${name} brightness`,
        0,
        4,
        0.05,
        s.brightness,
        (v) => ((s.brightness = v), applyConfig()),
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
      checkbox('Shading', config.shading, (v) => ((config.shading = v), applyConfig())).root,
      checkbox('Jittered ray start', config.jitter, (v) => ((config.jitter = v), applyConfig()))
        .root,
      checkbox(
        'Empty-space skipping',
        config.skipping,
        (v) => ((config.skipping = v), applyConfig()),
      ).root,
      el('button', { type: 'button', id: 'reset-view' }, 'Reset view'),
    ),
  );
  const cropInputs = (['x', 'y', 'z'] as const).flatMap((axis, a) => [
    range(`Crop ${axis} min`, 0, 1, 0.01, 0, (v) => ((config.crop.min[a] = v), applyConfig())).root,
    range(`Crop ${axis} max`, 0, 1, 0.01, 1, (v) => ((config.crop.max[a] = v), applyConfig())).root,
  ]);
  const clipCount = el('output', {}, '0 planes');
  const clipOffset = range('Clip offset (mm)', -100, 100, 1, 0, (v) => {
    const planes = config.clipPlanes;
    const last = planes.at(-1);
    if (!last) return;
    const target = viewer.controls.target;
    last[3] = -(last[0] * target.x + last[1] * target.y + last[2] * target.z) + v;
    applyConfig();
  });
  const addClip = el('button', { type: 'button' }, 'Add clip plane facing the view');
  addClip.addEventListener('click', () => {
    if (config.clipPlanes.length >= MAX_CLIP_PLANES) return;
    // Keep the half-space away from the viewer, through the orbit target.
    const n = new THREE.Vector3()
      .subVectors(viewer.controls.target, viewer.camera.position)
      .normalize();
    const t = viewer.controls.target;
    config.clipPlanes.push([n.x, n.y, n.z, -n.dot(t)]);
    clipOffset.input.value = '0';
    clipCount.textContent = `${config.clipPlanes.length} planes`;
    applyConfig();
  });
  const clearClip = el('button', { type: 'button' }, 'Remove clip planes');
  clearClip.addEventListener('click', () => {
    config.clipPlanes.length = 0;
    clipCount.textContent = '0 planes';
    applyConfig();
  });
  panel.append(section('Clipping', addClip, clearClip, clipCount, clipOffset.root, ...cropInputs));
  // The device starts at the centre of the MR volume, its axis along +x (patient left: roughly
  // right atrium → left atrium); the user moves it onto the defect.
  const home = () => ({
    position: gridBounds(m.grids[m.modalities.mr!.grid]!).center as V3,
    axis: [1, 0, 0] as V3,
  });
  config.occluder.pose.position = [...home().position];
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
  gizmo.addEventListener(
    'dragging-changed',
    (e) => (viewer.controls.enabled = !(e as unknown as { value: boolean }).value),
  );
  gizmo.addEventListener('change', () => viewer.requestRender());
  gizmo.addEventListener('objectChange', () => {
    config.occluder.pose.position = anchor.position.toArray() as V3;
    config.occluder.pose.rotation = anchor.quaternion.toArray() as [number, number, number, number];
    occluderPanel.sync();
    applyConfig();
  });
  const occluderPanel = createOccluderPanel(
    config.occluder,
    home,
    () => {
      applyConfig();
      if (gizmoHelper.visible && !gizmo.dragging) showGizmo(true);
    },
    showGizmo,
  );
  showGizmo(false);
  const gizmoMode = select('Gizmo mode', ['translate', 'rotate'], 'translate', (v) =>
    gizmo.setMode(v as 'translate' | 'rotate'),
  );
  occluderPanel.root.append(gizmoMode.root);
  panel.append(occluderPanel.root);
  const caliper = createCaliper($('viewport'), (size) => {
    config.occluder.shape.size = size;
    occluderPanel.sync();
    applyConfig();
  });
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
    occluderPanel.pick(ray.ray.origin.toArray() as V3, ray.ray.direction.toArray() as V3);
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
    playback.phaseAtAnchor = currentPosition();
    playback.anchorTime = now();
    playback.bpm = v;
  });
  phaseInput = el('input', {
    type: 'range',
    min: '0',
    max: String(mrTimes.length - 1),
    step: '1',
    value: '0',
  });
  phaseInput.addEventListener('input', () => {
    if (playback.playing) setPlaying(false);
    playback.phaseAtAnchor = Number(phaseInput.value);
    showPosition(playback.phaseAtAnchor);
  });
  phaseLabel = el('output', {}, '–');
  bar.append(
    playButton,
    el('label', {}, 'Heart rate (bpm)', bpm),
    el('label', {}, 'Phase', phaseInput),
    phaseLabel,
    select('Playback mode', ['cyclic', 'pingpong'], playback.mode, (v) => {
      playback.phaseAtAnchor = currentPosition();
      playback.anchorTime = now();
      playback.mode = v as Playback['mode'];
    }).root,
    checkbox('Interpolate phases', config.temporalInterpolation, (v) => {
      config.temporalInterpolation = v;
      applyConfig();
      showPosition(currentPosition());
    }).root,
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
    if (e.key === ' ') {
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

  // ---- data ----
  let firstShown = false;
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
        showPosition(0);
        viewer.renderNow();
        probe.ready = true;
      } else if (firstShown) {
        refreshOccupancy(true);
      }
    },
  });
  residency = res;

  /** The CPU reference's view of what is on screen now (for picking and tests). */
  function sceneNow(): ReferenceScene {
    const gl = viewer.renderer.getContext();
    const cam = viewer.camera;
    cam.updateMatrixWorld();
    const inv = new THREE.Matrix4()
      .multiplyMatrices(cam.projectionMatrix, cam.matrixWorldInverse)
      .invert()
      .transpose();
    const any = <T>(list: (T | undefined)[], k: number) =>
      list[k] ?? list.find((x) => x !== undefined)!;
    const scene: ReferenceScene = {
      width: gl.drawingBufferWidth,
      height: gl.drawingBufferHeight,
      invViewProj: inv.elements.slice(),
      cameraPosition: cam.position.toArray(),
      worldToTex: worldToTex(res.mrGrid),
      mrDims: res.mrGrid.dims,
      mr0: any(res.mrData, probe.mr.k0),
      mr1: any(res.mrData, probe.mr.k1),
      phaseFrac: probe.mr.frac,
      lut: lutRgba,
      params: volumeMaterialParams(config, { hasUltrasound: hasUs }),
      refStepMm: viewer.material.uniforms.uRefStepMm!.value as number,
      background: (viewer.material.uniforms.uBackground!.value as THREE.Color).toArray() as [
        number,
        number,
        number,
      ],
      pixelAngle: viewer.material.uniforms.uPixelAngle!.value as number,
    };
    if (probe.us && res.usGrid) {
      Object.assign(scene, {
        worldToUsTex: res.worldToUsTex(probe.us.k0),
        usDims: res.usGrid.dims,
        us0: any(res.usData, probe.us.k0),
        us1: any(res.usData, probe.us.k1),
        usFrac: probe.us.frac,
      });
    }
    return scene;
  }
  probe.caliper = () => ({ points: caliper.points, diameterMm: caliper.diameterMm });
  probe.project = (p) => {
    viewer.camera.updateMatrixWorld();
    const v = new THREE.Vector3(...p).project(viewer.camera);
    const r = viewer.renderer.domElement.getBoundingClientRect();
    return [r.left + ((v.x + 1) / 2) * r.width, r.top + ((1 - v.y) / 2) * r.height];
  };
  probe.snapshot = () => {
    viewer.renderNow();
    const gl = viewer.renderer.getContext();
    const w = gl.drawingBufferWidth,
      h = gl.drawingBufferHeight;
    const pixels = new Uint8Array(w * h * 4);
    gl.readPixels(0, 0, w, h, gl.RGBA, gl.UNSIGNED_BYTE, pixels);
    const cam = viewer.camera;
    const invViewProj = new THREE.Matrix4()
      .multiplyMatrices(cam.projectionMatrix, cam.matrixWorldInverse)
      .invert();
    let bin = '';
    for (let i = 0; i < pixels.length; i += 0x8000)
      bin += String.fromCharCode(...pixels.subarray(i, i + 0x8000));
    return {
      width: w,
      height: h,
      pixelsBase64: btoa(bin),
      invViewProj: invViewProj.clone().transpose().elements.slice(),
      cameraPosition: cam.position.toArray(),
      worldToTex: worldToTex(res.mrGrid),
      worldToUsTex: probe.us ? res.worldToUsTex(probe.us.k0) : null,
      params: volumeMaterialParams(config, { hasUltrasound: hasUs }),
      refStepMm: viewer.material.uniforms.uRefStepMm!.value,
      background: (viewer.material.uniforms.uBackground!.value as THREE.Color).toArray(),
      lut: Array.from(lutRgba),
      mr: probe.mr,
      us: probe.us,
      renderer: rendererInfo(gl),
      pixelAngle: viewer.material.uniforms.uPixelAngle!.value as number,
    };
  };
  probe.configure = (patch) => {
    const p = patch as Partial<VolumeConfig> & {
      quality?: QualityPreset;
      luts?: Partial<LutChoice>;
      lutPoints?: Partial<Record<ChannelId, LutPoint[] | null>>;
      stepMm?: number | null;
      position?: number;
    };
    const { quality: q, luts: l, lutPoints, stepMm, position, ...rest } = p;
    const { occluder, ...others } = rest;
    Object.assign(config, others);
    if (occluder) {
      const { pose, shape, ...flat } = occluder as Partial<OccluderConfig>;
      Object.assign(config.occluder, flat);
      if (pose) Object.assign(config.occluder.pose, pose);
      if (shape) Object.assign(config.occluder.shape, shape);
      occluderPanel.sync();
    }
    if (q) quality = q;
    if (stepMm !== undefined) stepOverrideMm = stepMm;
    for (const [id, pts] of Object.entries(lutPoints ?? {})) {
      if (pts) customLuts[id as ChannelId] = pts;
      else delete customLuts[id as ChannelId];
    }
    if (l) Object.assign(luts, l);
    applyLuts();
    applyConfig();
    if (position !== undefined) {
      playback.phaseAtAnchor = position;
      showPosition(position);
    }
    return probe.compiledDefines;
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
  if (id === 'us') {
    const d = r.usData[0];
    if (!d) return null;
    for (const v of d) h[v]!++;
    return h;
  }
  const d = r.mrData[0];
  if (!d) return null;
  const c = { mr: 0, laa: 1, myo: 2, rav: 3 }[id];
  for (let i = c; i < d.length; i += 4) h[d[i]!]!++;
  return h;
}

function rendererInfo(gl: WebGLRenderingContext | WebGL2RenderingContext): string {
  const ext = gl.getExtension('WEBGL_debug_renderer_info');
  return ext
    ? String(gl.getParameter(ext.UNMASKED_RENDERER_WEBGL))
    : String(gl.getParameter(gl.RENDERER));
}

boot().catch((e: unknown) => showError(`Unexpected error: ${(e as Error).message}`));
