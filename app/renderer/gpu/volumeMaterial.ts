/** The fused raycasting ShaderMaterial (GLSL 3): defines and uniforms from volumeMaterialParams. */
import * as THREE from 'three';
import { volumeShaders } from './shaderSources.ts';
import { LUT_SIZE } from '../../shared/render/lut.ts';
import { definesKey } from '../../shared/render/shaderSwitches.ts';
import {
  defaultVolumeConfig,
  volumeMaterialParams,
  type VolumeParams,
} from '../../shared/render/volumeParams.ts';
import type { Mat4 } from '../../shared/math/mat4.ts';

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
  components: 1 | 2 | 4,
  filter: THREE.MagnificationTextureFilter = THREE.LinearFilter,
): THREE.Data3DTexture {
  const tex = new THREE.Data3DTexture(data, dims[0], dims[1], dims[2]);
  tex.format =
    components === 4 ? THREE.RGBAFormat : components === 2 ? THREE.RGFormat : THREE.RedFormat;
  tex.type = THREE.UnsignedByteType;
  tex.minFilter = tex.magFilter = filter;
  tex.wrapS = tex.wrapT = tex.wrapR = THREE.ClampToEdgeWrapping;
  tex.generateMipmaps = false;
  tex.unpackAlignment = 1;
  tex.needsUpdate = true;
  return tex;
}

export type VolumeMaterial = THREE.ShaderMaterial & { uniforms: Record<string, THREE.IUniform> };

type ParamUniforms = VolumeParams['uniforms'];
type ParamValue = ParamUniforms[Exclude<keyof ParamUniforms, 'occluder'>];

/** The params' uniforms by GLSL name (the occluder's are grouped in the params, flat here). */
const paramUniforms = (p: VolumeParams): [string, ParamValue][] => {
  const { occluder, ...rest } = p.uniforms;
  return [...Object.entries(rest), ...Object.entries(occluder)] as [string, ParamValue][];
};

/** Uniforms the shader declares as `float name[N]`: plain arrays, never vectors. */
const FLOAT_ARRAYS = new Set(['uBlend', 'uBrightness', 'uOccDims']);

/**
 * The three.js value a param uniform starts as. One rule: numbers stay numbers; `float[]`
 * arrays and vec4 arrays stay arrays; uOccInvRot is a Matrix3 (row-major in the params, as the
 * CPU twin reads it); a `*Color` is a Color; any other 2–4 numbers are a vector.
 */
function threeValue(name: string, v: ParamValue): unknown {
  if (typeof v === 'number') return v;
  if (FLOAT_ARRAYS.has(name)) return [...v];
  if (name === 'uClipPlanes') return [];
  if (name === 'uOccInvRot') return new THREE.Matrix3();
  if (name.endsWith('Color')) return new THREE.Color();
  const vector = [THREE.Vector2, THREE.Vector3, THREE.Vector4][v.length - 2];
  if (!vector) throw new Error(`uniform ${name}: no three.js type for ${v.length} numbers`);
  return new vector();
}

/** Copy one param value into its uniform (one rule for every uniform: no list to keep in step). */
function setUniform(u: THREE.IUniform, v: ParamValue): void {
  const cur = u.value as unknown;
  if (typeof v === 'number') u.value = v;
  else if (cur instanceof THREE.Matrix3) cur.set(...(v as Parameters<THREE.Matrix3['set']>));
  else if (
    cur instanceof THREE.Color ||
    cur instanceof THREE.Vector2 ||
    cur instanceof THREE.Vector3 ||
    cur instanceof THREE.Vector4
  )
    cur.fromArray(v as number[]);
  else
    u.value = (v as readonly (number | readonly number[])[]).map((q) =>
      typeof q === 'number' ? q : new THREE.Vector4().fromArray(q),
    );
}

export function createVolumeMaterial(lut: THREE.DataArrayTexture): VolumeMaterial {
  const { vertex, fragment } = volumeShaders();
  // Textures, matrices and per-frame values the viewer sets; everything volumeMaterialParams
  // decides is added below from its own output, so a new param uniform needs no entry here.
  const uniforms: Record<string, THREE.IUniform> = {
    uMrGrid0: { value: null },
    uMrGrid1: { value: null },
    uUs0: { value: null },
    uUs1: { value: null },
    uOccupancy: { value: null },
    uGradTex: { value: null },
    uGradOffset: { value: 0 },
    uBlocks: { value: new THREE.Vector3(1, 1, 1) },
    uOccupiedMin: { value: new THREE.Vector3(0, 0, 0) },
    uOccupiedMax: { value: new THREE.Vector3(1, 1, 1) },
    uLut: { value: lut },
    uWorldToTex: { value: new THREE.Matrix4() },
    uWorldToUsTex: { value: new THREE.Matrix4() },
    uPhaseFrac: { value: 0 },
    uUsFrac: { value: 0 },
    uRefStepMm: { value: 1 },
    uBackground: { value: new THREE.Color(0, 0, 0) },
    uGradStep: { value: new THREE.Vector3(0.01, 0.01, 0.01) },
    uPixelAngle: { value: 0.001 },
    uInvViewProj: { value: new THREE.Matrix4() },
    uViewport: { value: new THREE.Vector2(1, 1) },
  };
  const initial = volumeMaterialParams(defaultVolumeConfig(), { hasUltrasound: true });
  for (const [name, v] of paramUniforms(initial)) {
    uniforms[name] = { value: threeValue(name, v) };
    setUniform(uniforms[name], v);
  }
  const material = new THREE.ShaderMaterial({
    glslVersion: THREE.GLSL3,
    vertexShader: vertex.code,
    fragmentShader: fragment.code,
    uniforms,
    defines: { ...initial.defines },
    side: THREE.BackSide, // back faces: rays start at the camera even when it is inside the box
    depthTest: false,
    depthWrite: false,
  });
  material.name = `volume(${fragment.sources.join(',')})`;
  return material as VolumeMaterial;
}

/** Apply pure params; a change of defines recompiles (three caches programs by defines). */
export function applyVolumeParams(material: VolumeMaterial, p: VolumeParams): void {
  if (definesKey(material.defines as Record<string, string>) !== definesKey(p.defines)) {
    material.defines = { ...p.defines };
    material.needsUpdate = true;
  }
  for (const [name, v] of paramUniforms(p)) setUniform(material.uniforms[name]!, v);
}

/** Per-frame camera uniforms: each pixel's ray, and the angle one pixel subtends. */
export function setCameraUniforms(
  u: Record<string, THREE.IUniform>,
  camera: THREE.PerspectiveCamera,
  width: number,
  height: number,
): void {
  camera.updateMatrixWorld();
  (u.uInvViewProj!.value as THREE.Matrix4)
    .multiplyMatrices(camera.projectionMatrix, camera.matrixWorldInverse)
    .invert();
  (u.uViewport!.value as THREE.Vector2).set(width, height);
  // The occluder's hit threshold follows the pixel footprint.
  u.uPixelAngle!.value = THREE.MathUtils.degToRad(camera.fov) / Math.max(1, height);
}
