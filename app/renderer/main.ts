/**
 * Renderer entry, shared by the Electron window and the browser build. Opens the study named by
 * ?study=<url> (default: the demo phantom served at ./study/), shows phase 0 as soon as it
 * arrives, and reports progress and errors in the page.
 */
import * as THREE from 'three';
import { createViewer } from './viewer.ts';
import { fetchSource } from './fetchSource.ts';
import { openStudy, type Study } from '../shared/study/reader.ts';
import { StudyError, gridOf } from '../shared/study/schema.ts';
import { buildLut, MR_LUT_PRESETS, type MrLutPreset } from '../shared/render/lut.ts';
import { worldToTex } from '../shared/render/volumeGeometry.ts';

const $ = <T extends HTMLElement>(id: string) => document.getElementById(id) as T;
const statusEl = $('status');
const errorEl = $('error');
const phaseInput = $<HTMLInputElement>('phase');
const phaseValue = $<HTMLOutputElement>('phase-value');
const lutSelect = $<HTMLSelectElement>('lut-preset');
const brightnessInput = $<HTMLInputElement>('brightness');
const qualitySelect = $<HTMLSelectElement>('quality');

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

/** Read-only probe for end-to-end tests and diagnostics; holds no patient data. */
const probe = {
  ready: false,
  frame: 0,
  error: null as string | null,
  phase: 0,
  snapshot: () => null as unknown,
};
(window as unknown as { __atrium: typeof probe }).__atrium = probe;

async function boot() {
  const viewer = createViewer($('viewport'), dpr);
  viewer.on('frame', (id) => (probe.frame = id));
  viewer.on('shaderError', showError);

  setStatus('Loading study…');
  let study: Study;
  try {
    study = await openStudy(fetchSource(studyUrl));
  } catch (e) {
    showError(
      e instanceof StudyError
        ? `Cannot open study: ${e.message}`
        : `Cannot open study: ${(e as Error).message}`,
    );
    return;
  }
  const m = study.manifest;
  const grid = gridOf(m, 'mr');
  const phases = m.modalities.mr!.phaseTimes.length;
  viewer.setGrid(grid);

  for (const name of Object.keys(MR_LUT_PRESETS)) lutSelect.add(new Option(name, name));
  let lutRgba = buildLut(MR_LUT_PRESETS['blood pool']);
  viewer.setLut(lutRgba);
  viewer.setStepMm(Number(qualitySelect.value));

  const volumes = new Map<number, Promise<Uint8Array>>();
  const loadPhase = (k: number) => {
    let p = volumes.get(k);
    if (!p) {
      p = study.loadChunk('mr', k);
      volumes.set(k, p);
      p.catch(() => volumes.delete(k));
    }
    return p;
  };
  let shown = -1;
  async function showPhase(k: number) {
    setStatus(`Loading phase ${k + 1} of ${phases}…`);
    try {
      const data = await loadPhase(k);
      viewer.setVolume(data, `mr/${k}`);
      shown = k;
      probe.phase = k;
      phaseValue.textContent = `${k + 1} / ${phases} (${Math.round(m.modalities.mr!.phaseTimes[k]! * 100)} % R-R)`;
      const [nx, ny, nz] = grid.dims;
      const [sx, sy, sz] = grid.spacing.map((s) => s.toFixed(2));
      setStatus(
        `Phase ${k + 1} of ${phases} · MR ${nx}×${ny}×${nz} at ${sx}×${sy}×${sz} mm · ${m.heartRateBpm} bpm`,
      );
    } catch (e) {
      showError(
        e instanceof StudyError
          ? `Cannot load study data: ${e.message}`
          : `Cannot load study data: ${(e as Error).message}`,
      );
    }
  }

  phaseInput.max = String(phases - 1);
  phaseInput.disabled = false;
  phaseInput.addEventListener('input', () => void showPhase(Number(phaseInput.value)));
  lutSelect.addEventListener('change', () => {
    lutRgba = buildLut(MR_LUT_PRESETS[lutSelect.value as MrLutPreset]);
    viewer.setLut(lutRgba);
  });
  brightnessInput.addEventListener('input', () =>
    viewer.setBrightness(Number(brightnessInput.value)),
  );
  qualitySelect.addEventListener('change', () => viewer.setStepMm(Number(qualitySelect.value)));
  $('reset-view').addEventListener('click', () => viewer.resetView());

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
    const u = viewer.material.uniforms;
    let bin = '';
    for (let i = 0; i < pixels.length; i += 0x8000)
      bin += String.fromCharCode(...pixels.subarray(i, i + 0x8000));
    return {
      width: w,
      height: h,
      pixelsBase64: btoa(bin),
      invViewProj: invViewProj.clone().transpose().elements.slice(), // row-major
      cameraPosition: cam.position.toArray(),
      worldToTex: worldToTex(grid),
      stepMm: u.uStepMm.value,
      refStepMm: u.uRefStepMm.value,
      maxSteps: u.uMaxSteps.value,
      brightness: u.uBrightness.value,
      background: u.uBackground.value.toArray(),
      lut: Array.from(lutRgba),
      phase: shown,
      renderer: rendererInfo(gl),
    };
  };

  await showPhase(0);
  if (probe.error) return;
  viewer.renderNow();
  probe.ready = true;
}

function rendererInfo(gl: WebGLRenderingContext | WebGL2RenderingContext): string {
  const ext = gl.getExtension('WEBGL_debug_renderer_info');
  return ext
    ? String(gl.getParameter(ext.UNMASKED_RENDERER_WEBGL))
    : String(gl.getParameter(gl.RENDERER));
}

boot().catch((e: unknown) => showError(`Unexpected error: ${(e as Error).message}`));
