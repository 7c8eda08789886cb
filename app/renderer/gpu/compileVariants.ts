/**
 * Compile the volume program for each define set and return the failures (the test of every
 * variant): each set on a clone of the mesh's material, three.js's own compile and link checks.
 */
import * as THREE from 'three';
import { annotateShaderLog } from '../../shared/render/shaderInclude.ts';
import type { VolumeParams } from '../../shared/render/volumeParams.ts';
import { applyVolumeParams } from './volumeMaterial.ts';
import type { GradientTexture } from './gradientTexture.ts';

/**
 * Start compiling the programs a frame with `p` will use — the volume's and, for still frames
 * from the precomputed gradient, the gradient pass's — without waiting for them: the compile
 * and link are issued now and nothing asks for their status until the first frame, so the GPU
 * process works on them while the phases load (with or without KHR_parallel_shader_compile,
 * which SwiftShader lacks). A clone with the same defines gets the same program (three caches
 * programs by defines and shader source); it is kept until the returned disposer runs (after the
 * volume's own material has drawn), so the program is not released in between.
 */
export function precompile(
  renderer: THREE.WebGLRenderer,
  camera: THREE.Camera,
  mesh: THREE.Mesh<THREE.BufferGeometry, THREE.ShaderMaterial>,
  p: VolumeParams,
  gradients: GradientTexture,
): () => void {
  const mat = mesh.material.clone();
  applyVolumeParams(mat, p);
  const probeMesh = new THREE.Mesh(mesh.geometry, mat);
  probeMesh.matrixAutoUpdate = false;
  probeMesh.matrix.copy(mesh.matrix);
  void renderer.compileAsync(new THREE.Scene().add(probeMesh), camera).catch(() => undefined);
  if ('USE_GRADIENT_TEXTURE' in mat.defines) gradients.precompile();
  return () => mat.dispose();
}

export function compileVariants(
  renderer: THREE.WebGLRenderer,
  camera: THREE.Camera,
  mesh: THREE.Mesh<THREE.BufferGeometry, THREE.ShaderMaterial>,
  defineSets: Record<string, string>[],
): { defines: string; log: string }[] {
  const material = mesh.material;
  const failures: { defines: string; log: string }[] = [];
  const tmpScene = new THREE.Scene();
  let lastLog = '';
  const previous = renderer.debug.onShaderError;
  renderer.debug.onShaderError = (gl, program, vs, fs) => {
    lastLog = [gl.getProgramInfoLog(program), gl.getShaderInfoLog(vs), gl.getShaderInfoLog(fs)]
      .filter(Boolean)
      .join('\n');
  };
  try {
    for (const defines of defineSets) {
      const mat = material.clone();
      mat.defines = { ...defines };
      const probeMesh = new THREE.Mesh(mesh.geometry, mat);
      probeMesh.matrixAutoUpdate = false;
      probeMesh.matrix.copy(mesh.matrix);
      tmpScene.add(probeMesh);
      lastLog = '';
      renderer.compile(tmpScene, camera);
      const program = (
        renderer.properties.get(mat) as {
          currentProgram?: { diagnostics?: { runnable: boolean }; getUniforms(): unknown };
        }
      ).currentProgram;
      program?.getUniforms(); // three checks compile and link status on first use
      if (lastLog || !program || program.diagnostics?.runnable === false)
        failures.push({
          defines: Object.keys(defines).sort().join(' '),
          log: annotateShaderLog(
            lastLog || 'no program',
            material.name.replace(/^volume\(|\)$/g, '').split(','),
          ),
        });
      tmpScene.remove(probeMesh);
      mat.dispose();
    }
  } finally {
    renderer.debug.onShaderError = previous;
  }
  return failures;
}
