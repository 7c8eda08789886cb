/**
 * Compile the volume program for each define set and return the failures (the test of every
 * variant): each set on a clone of the mesh's material, three.js's own compile and link checks.
 */
import * as THREE from 'three';
import { annotateShaderLog } from '../shared/render/shaderInclude.ts';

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
