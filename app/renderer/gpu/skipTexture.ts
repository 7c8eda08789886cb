/**
 * Empty-space skipping, as the volume shader reads it: the occupancy grid (app/shared/render/
 * occupancy.ts) becomes each block's distance to the nearest occupied one (`uOccupancy`, one R8
 * texel a block) and the box around the occupied blocks (`uOccupiedMin/Max`), with the blocks'
 * size in texture units (`uBlocks`). Uploaded when a table changes the grid, never by a frame, and
 * drawing nothing: skipping is exact, so the grid changes a frame's cost, never its picture.
 */
import * as THREE from 'three';
import { BLOCK_SIZE, occupiedBox, skipDistances } from '../../shared/render/occupancy.ts';
import { createVolumeTexture } from './volumeMaterial.ts';

type Dims = readonly [number, number, number];

export function createSkipTexture(
  renderer: THREE.WebGLRenderer,
  u: Record<string, THREE.IUniform>,
) {
  let texture: THREE.Data3DTexture | undefined;
  return {
    /** The MR grid's dims (voxels): blocks per texture unit. */
    setGrid(dims: Dims): void {
      // A block is BLOCK_SIZE voxels, as the CPU folds the ranges (the last block of an axis
      // whose size is no multiple of it is partial). Taking the block count instead shifted the
      // shader's blocks off the CPU's by up to most of a block at the far side of the volume,
      // and a narrow table then skipped blocks that were visible.
      u.uBlocks!.value = new THREE.Vector3(...dims.map((d) => d / BLOCK_SIZE));
    },
    /** A new occupancy grid (non-zero = occupied) over `blocks` of the MR grid's `dims`. */
    set(grid: Uint8Array, blocks: Dims, dims: Dims): void {
      // Each block's distance to the nearest occupied one: a ray leaps over the cube of empty
      // blocks around an empty one.
      const leaps = skipDistances(grid, blocks);
      if (!texture) {
        texture = createVolumeTexture(leaps, blocks, 1, THREE.NearestFilter);
        u.uOccupancy!.value = texture;
      } else {
        (texture.image.data as Uint8Array).set(leaps);
        texture.needsUpdate = true;
      }
      // The rays march only inside the occupied blocks' box.
      const box = occupiedBox(grid, blocks, dims);
      (u.uOccupiedMin!.value as THREE.Vector3).set(...box.min);
      (u.uOccupiedMax!.value as THREE.Vector3).set(...box.max);
      renderer.initTexture(texture); // now, never by a beating frame
    },
    dispose(): void {
      texture?.dispose();
    },
  };
}
