/**
 * 2D slices drawn by the viewer's own WebGL renderer from the textures already resident: the
 * slice material's texture and phase uniforms are the volume material's uniform objects
 * themselves, so a slice shows the phase on screen and follows the beat with nothing uploaded.
 * A pane is rendered into a render target and read back (a few hundred KB), then drawn on the
 * pane's 2D canvas, where its overlays go.
 */
import * as THREE from 'three';
import type { V3 } from '../../shared/math/vec3.ts';
import { DEFAULT_LUTS, presetPoints } from '../../shared/schema/lutPresets.ts';
import { MASK_CHANNELS, type ChannelId, type MrGridLayout } from '../../shared/schema/channels.ts';
import { sliceShaders } from './shaderSources.ts';
import type { Viewer } from './viewer.ts';

/** A slice plane: the world point at the pane's centre and the half-width and half-height vectors. */
export interface SlicePlane {
  origin: V3;
  right: V3;
  up: V3;
}

export interface SliceLook {
  window: number;
  level: number;
  source: 'mr' | 'us';
  /** Mask channels outlined (those shown in the 3D view). */
  masks: readonly ChannelId[];
}

export interface SliceRenderer {
  /** RGBA8, top row first, `width × height`. */
  render(
    plane: SlicePlane,
    look: SliceLook,
    width: number,
    height: number,
  ): Uint8ClampedArray<ArrayBuffer>;
  dispose(): void;
}

/** The outline colour of each mask: its default table's brightest colour. */
export const MASK_OUTLINE = MASK_CHANNELS.map((c) => {
  const top = presetPoints(c.id, DEFAULT_LUTS[c.id]).at(-1)!;
  return { id: c.id as ChannelId, rgb: [top.r, top.g, top.b] as V3 };
});

export function createSliceRenderer(viewer: Viewer, layout: MrGridLayout): SliceRenderer {
  const vol = viewer.material.uniforms;
  const { vertex, fragment } = sliceShaders();
  const pick = (id: ChannelId) => {
    const v = new THREE.Vector4(0, 0, 0, 0);
    const c = layout.texel[id];
    if (c !== undefined) v.setComponent(c, 1); // a mask the study lacks: no outline
    return v;
  };
  const material = new THREE.ShaderMaterial({
    glslVersion: THREE.GLSL3,
    vertexShader: vertex.code,
    fragmentShader: fragment.code,
    depthTest: false,
    depthWrite: false,
    uniforms: {
      // The volume material's own uniform objects: the same textures and phase, always.
      uMr0: vol.uMrGrid0!,
      uMr1: vol.uMrGrid1!,
      uFrac: vol.uPhaseFrac!,
      uUs0: vol.uUs0!,
      uUs1: vol.uUs1!,
      uUsFrac: vol.uUsFrac!,
      uWorldToTex: vol.uWorldToTex!,
      uWorldToUsTex: vol.uWorldToUsTex!,
      uOrigin: { value: new THREE.Vector3() },
      uRight: { value: new THREE.Vector3() },
      uUp: { value: new THREE.Vector3() },
      uPixel: { value: new THREE.Vector2() },
      uWindow: { value: 1 },
      uLevel: { value: 0.5 },
      uSource: { value: 0 },
      uMaskPick: { value: MASK_OUTLINE.map((m) => pick(m.id)) },
      uMaskColor: { value: MASK_OUTLINE.map((m) => new THREE.Vector3(...m.rgb)) },
      uMaskOn: { value: MASK_OUTLINE.map(() => 0) },
    },
  });
  material.name = `slice(${fragment.sources.join(',')})`;
  const scene = new THREE.Scene();
  const quad = new THREE.Mesh(new THREE.PlaneGeometry(2, 2), material);
  quad.frustumCulled = false;
  scene.add(quad);
  const camera = new THREE.OrthographicCamera(-1, 1, 1, -1, 0, 1);
  let target: THREE.WebGLRenderTarget | null = null;
  let buf = new Uint8Array(0);

  return {
    render(plane, look, width, height) {
      const u = material.uniforms;
      (u.uOrigin!.value as THREE.Vector3).fromArray(plane.origin);
      (u.uRight!.value as THREE.Vector3).fromArray(plane.right);
      (u.uUp!.value as THREE.Vector3).fromArray(plane.up);
      (u.uPixel!.value as THREE.Vector2).set(1 / width, 1 / height);
      u.uWindow!.value = look.window;
      u.uLevel!.value = look.level;
      u.uSource!.value = look.source === 'us' && vol.uUs0!.value ? 1 : 0;
      u.uMaskOn!.value = MASK_OUTLINE.map((m) => (look.masks.includes(m.id) ? 1 : 0));
      if (!target || target.width !== width || target.height !== height) {
        target?.dispose();
        target = new THREE.WebGLRenderTarget(width, height, { depthBuffer: false });
        buf = new Uint8Array(width * height * 4);
      }
      const renderer = viewer.renderer;
      const previous = renderer.getRenderTarget();
      try {
        renderer.setRenderTarget(target);
        renderer.render(scene, camera);
        renderer.readRenderTargetPixels(target, 0, 0, width, height, buf);
      } finally {
        renderer.setRenderTarget(previous);
      }
      // GL rows are bottom first; the canvas wants top first.
      const out = new Uint8ClampedArray(buf.length);
      const row = width * 4;
      for (let y = 0; y < height; y++)
        out.set(buf.subarray((height - 1 - y) * row, (height - y) * row), y * row);
      return out;
    },
    dispose() {
      target?.dispose();
      material.dispose();
      quad.geometry.dispose();
    },
  };
}
