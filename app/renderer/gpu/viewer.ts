/**
 * The 3D view: one WebGL2 canvas, a camera with orbit controls, the volume proxy box, and an
 * on-demand render loop. State changes mark the frame dirty and one rAF draws; while the heart
 * beats, a per-frame hook advances the clock-derived phase before each draw.
 */
import * as THREE from 'three';
import { OrbitControls } from 'three/addons/controls/OrbitControls.js';
import {
  createLutTexture,
  createVolumeMaterial,
  applyVolumeParams,
  setCameraUniforms,
  toMatrix4,
} from './volumeMaterial.ts';
import { instrumentUploads, type UploadCounter } from './uploadCounter.ts';
import type { Residency } from './residency.ts';
import { gridBounds, texToWorld, worldToTex } from '../../shared/render/volumeGeometry.ts';
import { annotateShaderLog } from '../../shared/render/shaderInclude.ts';
import type { VolumeParams } from '../../shared/render/volumeParams.ts';
import { channelMacro, LUT_ROWS, MR_GRID_CHANNELS } from '../../shared/schema/channels.ts';
import type { PhasePair } from '../../shared/render/playback.ts';
import { createFrameLoop } from './frameLoop.ts';
import { compileVariants, precompile } from './compileVariants.ts';
import { createGradientTexture } from './gradientTexture.ts';
import { createSkipTexture } from './skipTexture.ts';

export interface ViewerEvents {
  frame: (frameId: number) => void;
  shaderError: (message: string) => void;
  interaction: (active: boolean) => void;
  cameraChange: () => void;
}

export interface Viewer {
  readonly renderer: THREE.WebGLRenderer;
  readonly camera: THREE.PerspectiveCamera;
  readonly controls: OrbitControls;
  /** Overlays (the occluder gizmo) are added here; the volume proxy ignores depth. */
  readonly scene: THREE.Scene;
  readonly material: ReturnType<typeof createVolumeMaterial>;
  readonly uploads: UploadCounter;
  setResidency(r: Residency): void;
  setParams(p: VolumeParams): void;
  setLutRows(rgba: Uint8Array): void;
  setOccupancy(grid: Uint8Array): void;
  /** Bind the resident textures of an MR and an ultrasound phase pair (no upload). */
  setFrame(mr: PhasePair, us: PhasePair | null): void;
  resetView(): void;
  requestRender(): void;
  /** Called before every frame while set (playback); returns false to stop animating. */
  setAnimator(fn: (() => void) | null): void;
  /** Draw now (synchronously) and return the frame id. */
  renderNow(): number;
  /** Render into a float target and return RGBA floats (bottom row first): NaN and Inf survive. */
  renderFloat(): Float32Array;
  /** Start compiling the first frame's programs for `p` while the phases load (compileVariants.ts). */
  precompile(p: VolumeParams): void;
  /** Compile the volume program for each define set; returns the failures (test of every variant). */
  compileVariants(defineSets: Record<string, string>[]): { defines: string; log: string }[];
  on<K extends keyof ViewerEvents>(event: K, fn: ViewerEvents[K]): () => void;
  readonly frameId: number;
  /**
   * The resolution now (1 = full; less while the picture moves on a slow renderer), the measured
   * cost of a full-size frame and the frame time interaction aims at.
   */
  resolution(): { scale: number; fullFrameMs: number | null; targetMs: number };
  /** Stop drawing and free the GL resources and the canvas. */
  dispose(): void;
}

export interface ViewerOptions {
  /** Frame time to hold while the picture moves, ms (default 33). */
  targetFrameMs?: number;
  /** Reduce the resolution while moving (default true). */
  adaptive?: boolean;
  /** Draw frames (default true); false: a session without a picture (the sync bench's crowd). */
  draw?: boolean;
}

type Uniforms = Record<string, THREE.IUniform>;

/** The WebGL2 renderer on a new canvas in `container`, labelled and focusable. */
function createCanvasRenderer(container: HTMLElement, pixelRatio: number): THREE.WebGLRenderer {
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
  renderer.domElement.tabIndex = 0;
  return renderer;
}

/** The viewer's listeners, by event (`on` returns its disposer). */
function createViewerEvents() {
  const listeners: { [K in keyof ViewerEvents]: Set<ViewerEvents[K]> } = {
    frame: new Set(),
    shaderError: new Set(),
    interaction: new Set(),
    cameraChange: new Set(),
  };
  return {
    emit<K extends keyof ViewerEvents>(k: K, ...args: Parameters<ViewerEvents[K]>) {
      for (const fn of listeners[k]) (fn as (...a: Parameters<ViewerEvents[K]>) => void)(...args);
    },
    on<K extends keyof ViewerEvents>(event: K, fn: ViewerEvents[K]) {
      listeners[event].add(fn as never);
      return () => listeners[event].delete(fn as never);
    },
    clear() {
      for (const set of Object.values(listeners)) set.clear();
    },
  };
}

/** A failed compile's logs, each line named by its chunk for the material's defines. */
function shaderErrorMessage(
  gl: WebGLRenderingContext,
  program: WebGLProgram,
  vs: WebGLShader,
  fs: WebGLShader,
  materialName: string,
): string {
  const log = [gl.getProgramInfoLog(program), gl.getShaderInfoLog(vs), gl.getShaderInfoLog(fs)]
    .filter(Boolean)
    .join('\n');
  return `shader compile failed: ${annotateShaderLog(log, materialName.replace(/^volume\(|\)$/g, '').split(','))}`;
}

/** The nearest resident texture to phase k (phases stream in; never sample a missing one). */
function resident(list: (THREE.Data3DTexture | undefined)[], k: number) {
  for (let d = 0; d < list.length; d++) {
    const a = list[(k + d) % list.length] ?? list[(k - d + list.length) % list.length];
    if (a) return a;
  }
  return null;
}

/** Set a uniform; whether that changed it. */
const bind = (u: Uniforms, k: string, v: unknown) => u[k]!.value !== v && ((u[k]!.value = v), true);

/**
 * Bind the resident textures of an MR and an ultrasound phase pair; whether anything changed
 * (the same bound again — a phase arriving while another is shown — draws nothing).
 */
function bindPhases(u: Uniforms, r: Residency, mr: PhasePair, us: PhasePair | null): boolean {
  let changed = bind(u, 'uMrGrid0', resident(r.mr, mr.k0));
  changed = bind(u, 'uMrGrid1', resident(r.mr, mr.k1)) || changed;
  changed = bind(u, 'uPhaseFrac', mr.frac) || changed;
  if (us && r.usGrid) {
    changed = bind(u, 'uUs0', resident(r.us, us.k0)) || changed;
    changed = bind(u, 'uUs1', resident(r.us, us.k1)) || changed;
    changed = bind(u, 'uUsFrac', us.frac) || changed;
    u.uWorldToUsTex!.value = toMatrix4(r.worldToUsTex(us.k0));
  }
  return changed;
}

/** The volume seen from the front (anterior, head up), its whole bounding sphere in view. */
function frameVolume(
  camera: THREE.PerspectiveCamera,
  controls: OrbitControls,
  bounds: { center: [number, number, number]; radius: number },
) {
  const { center, radius } = bounds;
  const dist = (radius / Math.sin(THREE.MathUtils.degToRad(camera.fov / 2))) * 0.85;
  camera.up.set(0, 0, 1); // superior up
  orbitAbout(controls, camera.up);
  camera.position.set(center[0], center[1] - dist, center[2]); // anterior view (LPS: −y is anterior)
  // No depth test is used, so a small near plane costs nothing and never cuts into the volume
  // when the user orbits close or flies inside.
  camera.near = 0.5;
  camera.far = dist + radius * 4;
  camera.updateProjectionMatrix();
  controls.target.set(...center);
  controls.update();
}

/** Draw once into a float target (after `prepare(width, height)`) and read it back. */
function renderToFloats(
  renderer: THREE.WebGLRenderer,
  scene: THREE.Scene,
  camera: THREE.PerspectiveCamera,
  prepare: (width: number, height: number) => void,
): Float32Array {
  const size = renderer.getDrawingBufferSize(new THREE.Vector2());
  const target = new THREE.WebGLRenderTarget(size.x, size.y, {
    type: THREE.FloatType,
    format: THREE.RGBAFormat,
    depthBuffer: false,
  });
  try {
    prepare(size.x, size.y);
    renderer.setRenderTarget(target);
    renderer.render(scene, camera);
    const out = new Float32Array(size.x * size.y * 4);
    renderer.readRenderTargetPixels(target, 0, 0, size.x, size.y, out);
    return out;
  } finally {
    renderer.setRenderTarget(null);
    target.dispose();
  }
}

export function createViewer(
  container: HTMLElement,
  pixelRatio: number,
  opts: ViewerOptions = {},
): Viewer {
  const renderer = createCanvasRenderer(container, pixelRatio);
  const uploads = instrumentUploads(renderer.getContext() as WebGL2RenderingContext);

  const events = createViewerEvents();
  renderer.debug.onShaderError = (gl, program, vs, fs) => {
    events.emit('shaderError', shaderErrorMessage(gl, program, vs, fs, material.name));
  };

  const scene = new THREE.Scene();
  const camera = new THREE.PerspectiveCamera(30, 1, 1, 5000);
  const controls = new OrbitControls(camera, renderer.domElement);
  controls.enableDamping = false;

  const lut = createLutTexture(LUT_ROWS);
  const material = createVolumeMaterial(lut);
  const u = material.uniforms;
  const mesh = new THREE.Mesh(new THREE.BoxGeometry(1, 1, 1).translate(0.5, 0.5, 0.5), material);
  mesh.matrixAutoUpdate = false;
  mesh.frustumCulled = false;
  scene.add(mesh);

  let residency: Residency | undefined;
  let bounds = { center: [0, 0, 0] as [number, number, number], radius: 100 };
  let frameId = 0;
  let releasePrecompiled: (() => void) | undefined;
  const loop = createFrameLoop({ renderer, pixelRatio, opts, draw });
  const { requestRender, renderNow } = loop;

  const resize = () => {
    const w = Math.max(1, container.clientWidth),
      h = Math.max(1, container.clientHeight);
    renderer.setSize(w, h, true);
    camera.aspect = w / h;
    camera.updateProjectionMatrix();
    requestRender();
  };
  const resizeObserver = new ResizeObserver(resize);
  resizeObserver.observe(container);

  const gradients = createGradientTexture(renderer);
  const skip = createSkipTexture(renderer, u);
  /** The standard preset's still frames shade from the phase's precomputed gradient. */
  const bindGradient = () => {
    if (!('USE_GRADIENT_TEXTURE' in material.defines) || !residency) return;
    const src = u.uMrGrid0!.value as THREE.Data3DTexture | null;
    if (!src) return;
    const g = gradients.of(src, residency.mrLayout.texel.mr ?? 0, residency.mrLayout.components);
    u.uGradTex!.value = g.texture;
    u.uGradOffset!.value = g.offset;
  };
  function draw(): number {
    bindGradient();
    const gl = renderer.getContext();
    setCameraUniforms(u, camera, gl.drawingBufferWidth, gl.drawingBufferHeight);
    // Nothing before a study is resident (it would compile the default program for nothing).
    if (opts.draw !== false && residency) {
      renderer.render(scene, camera);
      releasePrecompiled?.(); // drawn with its own program now: the clone may go
      releasePrecompiled = undefined;
    }
    frameId++;
    events.emit('frame', frameId);
    return frameId;
  }
  controls.addEventListener('change', () => {
    events.emit('cameraChange');
    requestRender();
  });
  controls.addEventListener('start', () => {
    loop.setDragging(true);
    events.emit('interaction', true);
  });
  controls.addEventListener('end', () => {
    loop.setDragging(false);
    events.emit('interaction', false);
  });

  function resetView() {
    frameVolume(camera, controls, bounds);
    requestRender();
  }

  return {
    renderer,
    camera,
    controls,
    scene,
    material,
    uploads,
    setResidency(r) {
      residency = r;
      const g = r.mrGrid;
      bounds = gridBounds(g);
      mesh.matrix.copy(toMatrix4(texToWorld(g)));
      mesh.matrixWorldNeedsUpdate = true;
      u.uWorldToTex!.value = toMatrix4(worldToTex(g));
      u.uRefStepMm!.value = Math.min(...g.spacing); // opacities are defined per voxel of the finest axis
      skip.setGrid(g.dims);
      resetView();
    },
    setParams(p) {
      applyVolumeParams(material, p);
      if (residency) {
        // Shading takes its gradient on the MR grid when any of its channels is on.
        const onMrGrid = MR_GRID_CHANNELS.some((id) => channelMacro('CH', id) in p.defines);
        const shadeGrid = onMrGrid ? residency.mrGrid : (residency.usGrid ?? residency.mrGrid);
        u.uGradStep!.value = new THREE.Vector3(
          1 / shadeGrid.dims[0],
          1 / shadeGrid.dims[1],
          1 / shadeGrid.dims[2],
        );
      }
      requestRender();
    },
    setLutRows(rgba) {
      (lut.image.data as Uint8Array).set(rgba);
      lut.needsUpdate = true;
      requestRender();
    },
    setOccupancy(grid) {
      // No frame: skipping is exact, so the grid changes a frame's cost, never its picture.
      if (residency) skip.set(grid, residency.blocks, residency.mrGrid.dims);
    },
    setFrame(mr, us) {
      if (residency && bindPhases(u, residency, mr, us)) requestRender();
    },
    resetView,
    requestRender,
    setAnimator: loop.setAnimator,
    renderNow,
    renderFloat: () =>
      renderToFloats(renderer, scene, camera, (w, h) => {
        bindGradient();
        setCameraUniforms(u, camera, w, h);
      }),
    compileVariants: (defineSets) => compileVariants(renderer, camera, mesh, defineSets),
    precompile(p) {
      if (opts.draw !== false)
        releasePrecompiled = precompile(renderer, camera, mesh, p, gradients);
    },
    on: events.on,
    get frameId() {
      return frameId;
    },
    resolution: () => ({
      scale: loop.adaptive.scale,
      fullFrameMs: loop.adaptive.fullFrameMs,
      targetMs: loop.adaptive.targetMs,
    }),
    dispose() {
      loop.stop();
      resizeObserver.disconnect();
      gradients.dispose();
      skip.dispose();
      controls.dispose();
      events.clear();
      renderer.dispose();
      renderer.domElement.remove();
    },
  };
}

/**
 * Tell the orbit control which way is up. three.js's OrbitControls (0.187) takes the camera's up
 * vector once, when it is made, into a private quaternion; the app sets the camera head-up
 * (superior, +z) afterwards and a shared or restored view may bring another up, so without this
 * a sideways drag rotates about the wrong axis (from the front view: hardly at all).
 */
export function orbitAbout(controls: OrbitControls, up: THREE.Vector3): void {
  const c = controls as unknown as { _quat?: THREE.Quaternion; _quatInverse?: THREE.Quaternion };
  if (!(c._quat instanceof THREE.Quaternion) || !(c._quatInverse instanceof THREE.Quaternion))
    throw new Error('OrbitControls: _quat/_quatInverse are not what three 0.187 had');
  c._quat.setFromUnitVectors(up.clone().normalize(), new THREE.Vector3(0, 1, 0));
  c._quatInverse.copy(c._quat).invert();
}
