/**
 * The starting alignment a user gives (`--us-init <file>`), checked before the importer uses it.
 * Pure: the command line reads the file, this reads its text.
 */
/**
 * A starting alignment as a user gives one (`--us-init <file>`): the ultrasound → MR matrix,
 * 4×4 row-major, as 16 numbers (a JSON array, or separated by blanks or commas). Rigid only —
 * both volumes are in mm: the rotation's columns orthonormal and right-handed within 1e-3,
 * the last row 0 0 0 1. Throws with what is wrong.
 */
export function parseUsInit(text: string): number[] {
  const t = text.trim();
  let v: unknown;
  try {
    v = t.startsWith('[') ? JSON.parse(t) : t.split(/[\s,]+/).map(Number);
  } catch {
    throw new Error('not a JSON array of 16 numbers');
  }
  const m = (Array.isArray(v) ? v.flat() : []) as unknown[];
  if (m.length !== 16 || !m.every((x) => typeof x === 'number' && Number.isFinite(x)))
    throw new Error(`16 finite numbers are needed (the 4×4 matrix, row-major); found ${m.length}`);
  const a = m as number[];
  if (a[12] !== 0 || a[13] !== 0 || a[14] !== 0 || a[15] !== 1)
    throw new Error('the last row must be 0 0 0 1');
  const col = (c: number) => [a[c]!, a[4 + c]!, a[8 + c]!];
  const dot = (x: number[], y: number[]) => x[0]! * y[0]! + x[1]! * y[1]! + x[2]! * y[2]!;
  for (let i = 0; i < 3; i++)
    for (let j = 0; j < 3; j++)
      if (Math.abs(dot(col(i), col(j)) - (i === j ? 1 : 0)) > 1e-3)
        throw new Error('the rotation is not orthonormal: a rigid transform (mm to mm) is needed');
  const [x, y, z] = [col(0), col(1), col(2)];
  const det =
    x[0]! * (y[1]! * z[2]! - y[2]! * z[1]!) -
    y[0]! * (x[1]! * z[2]! - x[2]! * z[1]!) +
    z[0]! * (x[1]! * y[2]! - x[2]! * y[1]!);
  if (det < 0) throw new Error('the matrix mirrors (determinant −1): a rotation is needed');
  return a;
}
