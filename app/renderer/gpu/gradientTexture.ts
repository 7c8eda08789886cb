/**
 * The precomputed gradient of the phase on screen (the standard preset's still frames): one GPU
 * pass per slice writes central differences of the MR intensity into a 3D render target
 * (shaders/gradient.frag.glsl), so each shaded sample fetches one texel instead of six: RGBA8
 * where the phase's differences fit it (the exact whole-number codes, gradientVolume.ts
 * gradientEncoding), else half float (RGBA16F). Nothing is uploaded: the pass reads the resident
 * phase. One phase is kept (the last one asked for); while the heart beats or the user drags,
 * the projection asks for on-the-fly differences instead, so no pass runs per frame.
 */
import * as THREE from 'three';
import { gradientShaders } from './shaderSources.ts';
import { gradientEncoding } from '../../shared/render/gradientVolume.ts';

/** Whether this context can render into a half-float target (EXT_color_buffer_float). */
export const canPrecomputeGradient = (renderer: THREE.WebGLRenderer) =>
  renderer.extensions.has('EXT_color_buffer_float');

export interface GradientTexture {
  /**
   * The gradient of `source` (a resident MR phase), computed if it is not the one kept, and what
   * its texels hold at no difference (the volume shader's uGradOffset).
   */
  of(
    source: THREE.Data3DTexture,
    mrComponent: number,
    stride: number,
  ): { texture: THREE.Data3DTexture; offset: number };
  /** Start compiling the pass's program now, without waiting for it (compileVariants.ts). */
  precompile(): void;
  /** Passes run so far (the bench and tests). */
  readonly passes: number;
  dispose(): void;
}

export function createGradientTexture(renderer: THREE.WebGLRenderer): GradientTexture {
  const { vertex, fragment } = gradientShaders();
  const material = new THREE.ShaderMaterial({
    glslVersion: THREE.GLSL3,
    vertexShader: vertex.code,
    fragmentShader: fragment.code,
    uniforms: {
      uSrc: { value: null },
      uLayer: { value: 0 },
      uComponent: { value: 0 },
      uUnorm8: { value: false },
    },
    depthTest: false,
    depthWrite: false,
  });
  const quad = new THREE.Mesh(new THREE.PlaneGeometry(2, 2), material);
  quad.frustumCulled = false;
  const scene = new THREE.Scene().add(quad);
  const camera = new THREE.Camera();
  let target: THREE.WebGL3DRenderTarget | null = null;
  let kept: THREE.Data3DTexture | null = null;
  let keptComponent = -1;
  let keptOffset = 0;
  let passes = 0;
  return {
    of(source, mrComponent, stride) {
      // Every still frame asks: the kept phase answers without looking at its voxels again.
      if (kept === source && keptComponent === mrComponent && target)
        return { texture: target.texture, offset: keptOffset };
      const { width: w, height: h, depth: d } = source.image;
      const unorm8 =
        gradientEncoding(source.image.data as Uint8Array, [w, h, d], stride, mrComponent) ===
        'unorm8';
      const offset = unorm8 ? 128 / 255 : 0;
      const type = unorm8 ? THREE.UnsignedByteType : THREE.HalfFloatType;
      if (
        !target ||
        target.width !== w ||
        target.height !== h ||
        target.depth !== d ||
        target.texture.type !== type
      ) {
        target?.dispose();
        target = new THREE.WebGL3DRenderTarget(w, h, d, { depthBuffer: false });
        target.texture.format = THREE.RGBAFormat;
        target.texture.type = type;
        target.texture.minFilter = target.texture.magFilter = THREE.LinearFilter;
        target.texture.wrapS =
          target.texture.wrapT =
          target.texture.wrapR =
            THREE.ClampToEdgeWrapping;
        target.texture.generateMipmaps = false;
      }
      const previous = renderer.getRenderTarget();
      material.uniforms.uSrc!.value = source;
      material.uniforms.uComponent!.value = mrComponent;
      material.uniforms.uUnorm8!.value = unorm8;
      for (let z = 0; z < d; z++) {
        material.uniforms.uLayer!.value = z;
        renderer.setRenderTarget(target, z);
        renderer.render(scene, camera);
      }
      renderer.setRenderTarget(previous);
      kept = source;
      keptComponent = mrComponent;
      keptOffset = offset;
      passes++;
      return { texture: target.texture, offset };
    },
    precompile() {
      // Compiled as it will draw, into a render target (three keys programs by the target's
      // colour space too: compiled for the canvas it would be compiled again).
      const into = new THREE.WebGLRenderTarget(1, 1);
      const previous = renderer.getRenderTarget();
      renderer.setRenderTarget(into);
      void renderer.compileAsync(scene, camera).catch(() => undefined);
      renderer.setRenderTarget(previous);
      into.dispose();
    },
    get passes() {
      return passes;
    },
    dispose() {
      target?.dispose();
      material.dispose();
      quad.geometry.dispose();
    },
  };
}
