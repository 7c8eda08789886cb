/**
 * An echo moved out of the MR's frame, as a scanner that stores it in its own coordinates would
 * hand it over: the phantom's ultrasound files written again with their frame moved by a rigid
 * world → world transform (usInit.test, bench:importEdges).
 */
import { join } from 'node:path';
import { multiply, rigid } from '../../app/shared/math/mat4.ts';
import type { PhantomInputs } from '../../preprocess/import/exportPhantom.ts';
import { readImagePath } from '../../preprocess/import/nodeImport.ts';
import { writeMeta } from '../../preprocess/import/writeFormats.ts';

/** The ultrasound files written again into `dir` with their frame moved by T0 (world → world). */
export async function movedUltrasound(
  inputs: PhantomInputs,
  dir: string,
  name: string,
  T0: number[],
): Promise<string[]> {
  const out: string[] = [];
  for (const [j, f] of inputs.us.entries()) {
    const v = (await readImagePath(f))[0]!;
    const g = join(dir, `${name}-${j}.mha`);
    writeMeta(g, { ...v, voxelToWorld: multiply(T0, v.voxelToWorld) });
    out.push(g);
  }
  return out;
}

/** Rotation (degrees about x and z) about the first ultrasound volume's centre, then a shift. */
export async function frameMove(
  inputs: PhantomInputs,
  rxDeg: number,
  rzDeg: number,
  shift: [number, number, number],
): Promise<number[]> {
  const v = (await readImagePath(inputs.us[0]!))[0]!;
  const m = v.voxelToWorld;
  const c = [0, 1, 2].map(
    (r) =>
      m[4 * r + 3]! +
      ((v.dims[0] - 1) / 2) * m[4 * r]! +
      ((v.dims[1] - 1) / 2) * m[4 * r + 1]! +
      ((v.dims[2] - 1) / 2) * m[4 * r + 2]!,
  ) as [number, number, number];
  const rad = Math.PI / 180;
  return multiply(
    rigid(0, 0, 0, [c[0] + shift[0], c[1] + shift[1], c[2] + shift[2]]),
    multiply(rigid(rxDeg * rad, 0, rzDeg * rad, [0, 0, 0]), rigid(0, 0, 0, [-c[0], -c[1], -c[2]])),
  );
}
