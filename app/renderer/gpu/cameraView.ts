/** The camera as the rest of the page speaks of it: a pose (presence, comments) and projection. */
import * as THREE from 'three';
import type { V3 } from '../../shared/math/vec3.ts';
import type { CameraPose } from '../../shared/scene/sceneDoc.ts';
import { orbitAbout, type Viewer } from './viewer.ts';

/** The camera as presence and comments hold it. */
export const cameraOf = (viewer: Viewer): CameraPose => ({
  position: viewer.camera.position.toArray() as V3,
  target: viewer.controls.target.toArray() as V3,
  up: viewer.camera.up.toArray() as V3,
  fov: viewer.camera.fov,
});

export function setCameraOf(viewer: Viewer, c: CameraPose) {
  viewer.camera.position.fromArray(c.position);
  viewer.camera.up.fromArray(c.up);
  orbitAbout(viewer.controls, viewer.camera.up);
  viewer.camera.fov = c.fov;
  viewer.camera.updateProjectionMatrix();
  viewer.controls.target.fromArray(c.target);
  viewer.controls.update();
  viewer.requestRender();
}

/** World point → viewport CSS pixels, or null behind the camera. */
export function toViewport(viewer: Viewer, p: V3): [number, number] | null {
  viewer.camera.updateMatrixWorld();
  const v = new THREE.Vector3(...p).project(viewer.camera);
  if (v.z < -1 || v.z > 1) return null;
  const c = viewer.renderer.domElement;
  return [((v.x + 1) / 2) * c.clientWidth, ((1 - v.y) / 2) * c.clientHeight];
}
