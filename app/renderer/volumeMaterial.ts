/** The raycasting ShaderMaterial (GLSL 3) over one uint8 channel and its lookup table. */
import * as THREE from 'three';
import { volumeShaders } from './shaderSources.ts';
import { LUT_SIZE } from '../shared/render/lut.ts';
import type { Mat4 } from '../shared/math/mat4.ts';

export interface VolumeUniforms {
  [name: string]: THREE.IUniform;
  uVolume: THREE.IUniform<THREE.Data3DTexture | null>;
  uLut: THREE.IUniform<THREE.DataTexture>;
  uWorldToTex: THREE.IUniform<THREE.Matrix4>;
  uStepMm: THREE.IUniform<number>;
  uRefStepMm: THREE.IUniform<number>;
  uMaxSteps: THREE.IUniform<number>;
  uBrightness: THREE.IUniform<number>;
  uBackground: THREE.IUniform<THREE.Color>;
}

/** A row-major manifest matrix as a three.js Matrix4 (three's set() takes rows). */
export function toMatrix4(m: Mat4): THREE.Matrix4 {
  const e = m as number[];
  return new THREE.Matrix4().set(...(e.slice(0, 16) as Parameters<THREE.Matrix4['set']>));
}

export function createLutTexture(rgba: Uint8Array): THREE.DataTexture {
  const tex = new THREE.DataTexture(rgba, LUT_SIZE, 1, THREE.RGBAFormat, THREE.UnsignedByteType);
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
): THREE.Data3DTexture {
  const tex = new THREE.Data3DTexture(data, dims[0], dims[1], dims[2]);
  tex.format = THREE.RedFormat;
  tex.type = THREE.UnsignedByteType;
  tex.minFilter = tex.magFilter = THREE.LinearFilter;
  tex.wrapS = tex.wrapT = tex.wrapR = THREE.ClampToEdgeWrapping;
  tex.generateMipmaps = false;
  tex.unpackAlignment = 1;
  tex.needsUpdate = true;
  return tex;
}

export function createVolumeMaterial(
  lut: THREE.DataTexture,
): THREE.ShaderMaterial & { uniforms: VolumeUniforms } {
  const { vertex, fragment } = volumeShaders();
  const uniforms: VolumeUniforms = {
    uVolume: { value: null },
    uLut: { value: lut },
    uWorldToTex: { value: new THREE.Matrix4() },
    uStepMm: { value: 0.75 },
    uRefStepMm: { value: 1 },
    uMaxSteps: { value: 2048 },
    uBrightness: { value: 1 },
    uBackground: { value: new THREE.Color(0, 0, 0) },
  };
  const material = new THREE.ShaderMaterial({
    glslVersion: THREE.GLSL3,
    vertexShader: vertex.code,
    fragmentShader: fragment.code,
    uniforms,
    side: THREE.BackSide, // back faces: rays start at the camera even when it is inside the box
    depthTest: false,
    depthWrite: false,
    transparent: false,
  });
  material.name = `volume(${fragment.sources.join(',')})`;
  return material as THREE.ShaderMaterial & { uniforms: VolumeUniforms };
}
