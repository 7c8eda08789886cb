/** The fused raycasting ShaderMaterial (GLSL 3): defines and uniforms from volumeMaterialParams. */
import * as THREE from 'three';
import { volumeShaders } from './shaderSources.ts';
import { LUT_SIZE } from '../shared/render/lut.ts';
import { definesKey, type VolumeParams } from '../shared/render/volumeParams.ts';
import type { Mat4 } from '../shared/math/mat4.ts';

/** A row-major manifest matrix as a three.js Matrix4 (three's set() takes rows). */
export function toMatrix4(m: Mat4): THREE.Matrix4 {
  return new THREE.Matrix4().set(...(m.slice(0, 16) as Parameters<THREE.Matrix4['set']>));
}

/** One layer per channel: linear filtering stays inside a channel's table. */
export function createLutTexture(rows: number): THREE.DataArrayTexture {
  const tex = new THREE.DataArrayTexture(new Uint8Array(LUT_SIZE * rows * 4), LUT_SIZE, 1, rows);
  tex.format = THREE.RGBAFormat;
  tex.type = THREE.UnsignedByteType;
  tex.minFilter = tex.magFilter = THREE.LinearFilter;
  tex.wrapS = tex.wrapT = THREE.ClampToEdgeWrapping;
  tex.generateMipmaps = false;
  tex.unpackAlignment = 1;
  tex.needsUpdate = true;
  return tex;
}

export function createVolumeTexture(
  data: Uint8Array,
  dims: readonly [number, number, number],
  components: 1 | 4,
  filter: THREE.MagnificationTextureFilter = THREE.LinearFilter,
): THREE.Data3DTexture {
  const tex = new THREE.Data3DTexture(data, dims[0], dims[1], dims[2]);
  tex.format = components === 4 ? THREE.RGBAFormat : THREE.RedFormat;
  tex.type = THREE.UnsignedByteType;
  tex.minFilter = tex.magFilter = filter;
  tex.wrapS = tex.wrapT = tex.wrapR = THREE.ClampToEdgeWrapping;
  tex.generateMipmaps = false;
  tex.unpackAlignment = 1;
  tex.needsUpdate = true;
  return tex;
}

export type VolumeMaterial = THREE.ShaderMaterial & { uniforms: Record<string, THREE.IUniform> };

export function createVolumeMaterial(lut: THREE.DataArrayTexture): VolumeMaterial {
  const { vertex, fragment } = volumeShaders();
  const uniforms: Record<string, THREE.IUniform> = {
    uMrGrid0: { value: null },
    uMrGrid1: { value: null },
    uUs0: { value: null },
    uUs1: { value: null },
    uOccupancy: { value: null },
    uBlocks: { value: new THREE.Vector3(1, 1, 1) },
    uLut: { value: lut },
    uWorldToTex: { value: new THREE.Matrix4() },
    uWorldToUsTex: { value: new THREE.Matrix4() },
    uPhaseFrac: { value: 0 },
    uUsFrac: { value: 0 },
    uStepMm: { value: 0.75 },
    uRefStepMm: { value: 1 },
    uMaxSteps: { value: 2048 },
    uBackground: { value: new THREE.Color(0, 0, 0) },
    uBlend: { value: [1, 1, 1, 1, 1] },
    uBrightness: { value: [1, 1, 1, 1, 1] },
    uPhong: { value: new THREE.Vector4(0.35, 0.75, 0.25, 24) },
    uGradStep: { value: new THREE.Vector3(0.01, 0.01, 0.01) },
    uCropMin: { value: new THREE.Vector3(0, 0, 0) },
    uCropMax: { value: new THREE.Vector3(1, 1, 1) },
    uClipPlanes: { value: [] as THREE.Vector4[] },
    uJitterSeed: { value: 1 },
    uOccInvRot: { value: new THREE.Matrix3() },
    uOccPos: { value: new THREE.Vector3() },
    uOccScale: { value: 1 },
    uOccDims: { value: new Array<number>(18).fill(0) },
    uOccCable: { value: 1 },
    uOccBound: { value: 1 },
    uOccMaxSteps: { value: 96 },
    uOccEpsilon: { value: 0.02 },
    uPixelAngle: { value: 0.001 },
    uOccColor: { value: new THREE.Color(0.78, 0.8, 0.84) },
    uOccBrightness: { value: 1 },
    uOccOpacity: { value: 1 },
  };
  const material = new THREE.ShaderMaterial({
    glslVersion: THREE.GLSL3,
    vertexShader: vertex.code,
    fragmentShader: fragment.code,
    uniforms,
    defines: {},
    side: THREE.BackSide, // back faces: rays start at the camera even when it is inside the box
    depthTest: false,
    depthWrite: false,
  });
  material.name = `volume(${fragment.sources.join(',')})`;
  return material as VolumeMaterial;
}

/** Apply pure params; a change of defines recompiles (three caches programs by defines). */
export function applyVolumeParams(material: VolumeMaterial, p: VolumeParams): void {
  const u = material.uniforms;
  if (definesKey(material.defines as Record<string, string>) !== definesKey(p.defines)) {
    material.defines = { ...p.defines };
    material.needsUpdate = true;
  }
  u.uBlend!.value = p.uniforms.uBlend;
  u.uBrightness!.value = p.uniforms.uBrightness;
  u.uStepMm!.value = p.uniforms.uStepMm;
  u.uMaxSteps!.value = p.uniforms.uMaxSteps;
  (u.uPhong!.value as THREE.Vector4).set(...p.uniforms.uPhong);
  (u.uCropMin!.value as THREE.Vector3).set(...p.uniforms.uCropMin);
  (u.uCropMax!.value as THREE.Vector3).set(...p.uniforms.uCropMax);
  u.uClipPlanes!.value = p.uniforms.uClipPlanes.map((q) => new THREE.Vector4(...q));
  u.uJitterSeed!.value = p.uniforms.uJitterSeed;
  const o = p.uniforms.occluder;
  (u.uOccInvRot!.value as THREE.Matrix3).set(...(o.uOccInvRot as Parameters<THREE.Matrix3['set']>));
  (u.uOccPos!.value as THREE.Vector3).set(...o.uOccPos);
  u.uOccScale!.value = o.uOccScale;
  u.uOccDims!.value = o.uOccDims;
  u.uOccCable!.value = o.uOccCable;
  u.uOccBound!.value = o.uOccBound;
  u.uOccMaxSteps!.value = o.uOccMaxSteps;
  u.uOccEpsilon!.value = o.uOccEpsilon;
  (u.uOccColor!.value as THREE.Color).setRGB(...o.uOccColor);
  u.uOccBrightness!.value = o.uOccBrightness;
  u.uOccOpacity!.value = o.uOccOpacity;
}
