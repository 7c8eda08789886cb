/**
 * What is on screen, as the CPU reference renderer reads it: the camera, the material's numbers
 * and the resident phases. `referenceScene` is what picking traces (the anatomy under a click
 * or the pointer); `snapshot` adds the GPU's pixels and the renderer's name, for the tests that
 * compare the image against the CPU reference.
 */
import * as THREE from 'three';
import type { PhasePair } from '../../shared/render/playback.ts';
import type { ReferenceScene } from '../../shared/render/cpuRaycast.ts';
import { pickSurface } from '../../shared/render/pick.ts';
import { worldToTex } from '../../shared/render/volumeGeometry.ts';
import type { VolumeParams } from '../../shared/render/volumeParams.ts';
import type { Residency } from './residency.ts';
import type { Viewer } from './viewer.ts';

export interface ShownState {
  mr: PhasePair;
  us: PhasePair | null;
  lut: Uint8Array;
  params: VolumeParams;
}

/** Inverse of projection · view, row-major (three.js stores column-major). */
function invViewProj(cam: THREE.PerspectiveCamera): number[] {
  cam.updateMatrixWorld();
  return new THREE.Matrix4()
    .multiplyMatrices(cam.projectionMatrix, cam.matrixWorldInverse)
    .invert()
    .transpose()
    .elements.slice();
}

const uniform = (viewer: Viewer, name: string) => viewer.material.uniforms[name]!.value as unknown;

function view(viewer: Viewer, res: Residency, s: ShownState) {
  return {
    invViewProj: invViewProj(viewer.camera),
    cameraPosition: viewer.camera.position.toArray(),
    worldToTex: worldToTex(res.mrGrid),
    params: s.params,
    refStepMm: uniform(viewer, 'uRefStepMm') as number,
    background: (uniform(viewer, 'uBackground') as THREE.Color).toArray() as [
      number,
      number,
      number,
    ],
    pixelAngle: uniform(viewer, 'uPixelAngle') as number,
  };
}

/** A phase's texels, or any resident phase's while that one is still loading. */
const resident = <T>(list: (T | undefined)[], k: number) =>
  list[k] ?? list.find((x) => x !== undefined)!;

export function referenceScene(viewer: Viewer, res: Residency, s: ShownState): ReferenceScene {
  const gl = viewer.renderer.getContext();
  const scene: ReferenceScene = {
    ...view(viewer, res, s),
    width: gl.drawingBufferWidth,
    height: gl.drawingBufferHeight,
    mrDims: res.mrGrid.dims,
    mr0: resident(res.mrData, s.mr.k0),
    mr1: resident(res.mrData, s.mr.k1),
    phaseFrac: s.mr.frac,
    lut: s.lut,
  };
  if (s.us && res.usGrid)
    Object.assign(scene, {
      worldToUsTex: res.worldToUsTex(s.us.k0),
      usDims: res.usGrid.dims,
      us0: resident(res.usData, s.us.k0),
      us1: resident(res.usData, s.us.k1),
      usFrac: s.us.frac,
    });
  return scene;
}

/** The frame drawn now, read back, with everything the CPU reference needs to redraw it. */
export function snapshot(viewer: Viewer, res: Residency, s: ShownState) {
  viewer.renderNow();
  const gl = viewer.renderer.getContext();
  const w = gl.drawingBufferWidth,
    h = gl.drawingBufferHeight;
  const pixels = new Uint8Array(w * h * 4);
  gl.readPixels(0, 0, w, h, gl.RGBA, gl.UNSIGNED_BYTE, pixels);
  let bin = '';
  for (let i = 0; i < pixels.length; i += 0x8000)
    bin += String.fromCharCode(...pixels.subarray(i, i + 0x8000));
  return {
    ...view(viewer, res, s),
    width: w,
    height: h,
    pixelsBase64: btoa(bin),
    worldToUsTex: s.us ? res.worldToUsTex(s.us.k0) : null,
    lut: Array.from(s.lut),
    mr: s.mr,
    us: s.us,
    renderer: rendererInfo(gl),
    level: res.level,
  };
}

export function rendererInfo(gl: WebGLRenderingContext | WebGL2RenderingContext): string {
  const ext = gl.getExtension('WEBGL_debug_renderer_info');
  return ext
    ? String(gl.getParameter(ext.UNMASKED_RENDERER_WEBGL))
    : String(gl.getParameter(gl.RENDERER));
}

/** What the projection has on screen now, as the CPU reference reads it. */
export const shownBy = (p: {
  frame: { mr: PhasePair; us: PhasePair | null };
  lutRgba: Uint8Array;
  params: VolumeParams;
}): ShownState => ({ mr: p.frame.mr, us: p.frame.us, lut: p.lutRgba, params: p.params });

/** The anatomy under a page point (CPU twin of the shader), or null. */
export function pickAt(
  viewer: Viewer,
  res: Residency,
  s: ShownState,
  clientX: number,
  clientY: number,
): [number, number, number] | null {
  const rect = viewer.renderer.domElement.getBoundingClientRect();
  const ratio = viewer.renderer.getContext().drawingBufferWidth / rect.width;
  const hit = pickSurface(
    referenceScene(viewer, res, s),
    Math.floor((clientX - rect.left) * ratio),
    Math.floor((rect.bottom - clientY) * ratio),
  );
  return hit ? [hit.point[0], hit.point[1], hit.point[2]] : null;
}
