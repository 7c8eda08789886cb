/**
 * The 3D view: one WebGL2 canvas, a camera with orbit controls, the volume proxy box, and an
 * on-demand render loop (state changes mark the frame dirty; one rAF draws).
 */
import * as THREE from 'three';
import { OrbitControls } from 'three/addons/controls/OrbitControls.js';
import {
  createLutTexture,
  createVolumeMaterial,
  createVolumeTexture,
  toMatrix4,
} from './volumeMaterial.ts';
import { gridBounds, texToWorld, worldToTex } from '../shared/render/volumeGeometry.ts';
import { annotateShaderLog } from '../shared/render/shaderInclude.ts';
import type { Grid } from '../shared/study/schema.ts';

export interface ViewerEvents {
  frame: (frameId: number) => void;
  shaderError: (message: string) => void;
}

export interface Viewer {
  readonly renderer: THREE.WebGLRenderer;
  readonly camera: THREE.PerspectiveCamera;
  readonly material: ReturnType<typeof createVolumeMaterial>;
  setGrid(grid: Grid): void;
  setVolume(data: Uint8Array, key: string): void;
  setLut(rgba: Uint8Array): void;
  setBrightness(v: number): void;
  setStepMm(v: number): void;
  resetView(): void;
  requestRender(): void;
  /** Draw now (synchronously) and return the frame id. */
  renderNow(): number;
  on<K extends keyof ViewerEvents>(event: K, fn: ViewerEvents[K]): () => void;
  readonly frameId: number;
}

export function createViewer(container: HTMLElement, pixelRatio: number): Viewer {
  const renderer = new THREE.WebGLRenderer({
    antialias: false,
    preserveDrawingBuffer: true,
    alpha: false,
    powerPreference: 'high-performance',
  });
  renderer.setPixelRatio(pixelRatio);
  renderer.setClearColor(0x000000, 1);
  container.appendChild(renderer.domElement);
  renderer.domElement.setAttribute('aria-label', 'Volume rendering');

  const listeners: { [K in keyof ViewerEvents]: Set<ViewerEvents[K]> } = {
    frame: new Set(),
    shaderError: new Set(),
  };
  renderer.debug.onShaderError = (gl, program, vs, fs) => {
    const log = [gl.getProgramInfoLog(program), gl.getShaderInfoLog(vs), gl.getShaderInfoLog(fs)]
      .filter(Boolean)
      .join('\n');
    const message = `shader compile failed: ${annotateShaderLog(log, material.name.replace(/^volume\(|\)$/g, '').split(','))}`;
    for (const fn of listeners.shaderError) fn(message);
  };

  const scene = new THREE.Scene();
  const camera = new THREE.PerspectiveCamera(30, 1, 1, 5000);
  const controls = new OrbitControls(camera, renderer.domElement);
  controls.enableDamping = false;

  const lut = createLutTexture(new Uint8Array(256 * 4));
  const material = createVolumeMaterial(lut);
  const box = new THREE.BoxGeometry(1, 1, 1).translate(0.5, 0.5, 0.5);
  const mesh = new THREE.Mesh(box, material);
  mesh.matrixAutoUpdate = false;
  mesh.frustumCulled = false;
  scene.add(mesh);

  let grid: Grid | undefined;
  let bounds = { center: [0, 0, 0] as [number, number, number], radius: 100 };
  const textures = new Map<string, THREE.Data3DTexture>();
  let dirty = false;
  let frameId = 0;

  const resize = () => {
    const w = Math.max(1, container.clientWidth),
      h = Math.max(1, container.clientHeight);
    renderer.setSize(w, h, true);
    camera.aspect = w / h;
    camera.updateProjectionMatrix();
    requestRender();
  };
  new ResizeObserver(resize).observe(container);

  function renderNow(): number {
    dirty = false;
    camera.updateMatrixWorld();
    renderer.render(scene, camera);
    frameId++;
    for (const fn of listeners.frame) fn(frameId);
    return frameId;
  }
  function requestRender() {
    if (dirty) return;
    dirty = true;
    requestAnimationFrame(() => {
      if (dirty) renderNow();
    });
  }
  controls.addEventListener('change', requestRender);

  function resetView() {
    const { center, radius } = bounds;
    const dist = (radius / Math.sin(THREE.MathUtils.degToRad(camera.fov / 2))) * 0.85;
    camera.up.set(0, 0, 1); // superior up
    camera.position.set(center[0], center[1] - dist, center[2]); // anterior view (LPS: −y is anterior)
    camera.near = Math.max(0.5, dist - radius * 1.5);
    camera.far = dist + radius * 2;
    camera.updateProjectionMatrix();
    controls.target.set(...center);
    controls.update();
    requestRender();
  }

  return {
    renderer,
    camera,
    material,
    setGrid(g) {
      grid = g;
      bounds = gridBounds(g);
      mesh.matrix.copy(toMatrix4(texToWorld(g)));
      mesh.matrixWorldNeedsUpdate = true;
      material.uniforms.uWorldToTex.value.copy(toMatrix4(worldToTex(g)));
      // Opacities are defined per voxel of the finest axis.
      material.uniforms.uRefStepMm.value = Math.min(...g.spacing);
      resetView();
    },
    setVolume(data, key) {
      if (!grid) throw new Error('setGrid first');
      let tex = textures.get(key);
      if (!tex) {
        tex = createVolumeTexture(data, grid.dims);
        textures.set(key, tex);
      }
      material.uniforms.uVolume.value = tex;
      requestRender();
    },
    setLut(rgba) {
      lut.image.data!.set(rgba);
      lut.needsUpdate = true;
      requestRender();
    },
    setBrightness(v) {
      material.uniforms.uBrightness.value = v;
      requestRender();
    },
    setStepMm(v) {
      material.uniforms.uStepMm.value = v;
      requestRender();
    },
    resetView,
    requestRender,
    renderNow,
    on(event, fn) {
      listeners[event].add(fn as never);
      return () => listeners[event].delete(fn as never);
    },
    get frameId() {
      return frameId;
    },
  };
}
