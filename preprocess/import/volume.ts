/**
 * The importer's in-memory volume (voxels on a millimetre grid: float32 where the importer
 * computes them, the reader's own type — a view, not a copy — where they were read), its
 * conversion to and from itk-wasm images, and the geometry checks every reader applies before it
 * allocates voxels.
 */
import { Image, ImageType } from 'itk-wasm';
import { columnNorms, det3 } from '../../app/shared/math/mat4.ts';
import { MAX_DIM, MAX_VOXELS_PER_GRID } from '../../app/shared/study/schema.ts';

export type Dims = [number, number, number];

/** Voxel storage: float32, or the integer or float type a reader gave (read-only use). */
export type Voxels =
  | Float32Array
  | Float64Array
  | Int8Array
  | Uint8Array
  | Int16Array
  | Uint16Array
  | Int32Array
  | Uint32Array;

export interface Volume {
  dims: Dims;
  /** mm per voxel along i, j, k (= column norms of voxelToWorld). */
  spacing: [number, number, number];
  /** Row-major 4×4, voxel index → world mm (the scanner's patient frame, LPS for DICOM). */
  voxelToWorld: number[];
  data: Voxels;
}

/**
 * What the user can give for a refused import to go through: 'heartRate', the patient's rate
 * (`--bpm N`, the import panel's "Heart rate" field), which no file of the MR carries.
 */
export type ImportNeed = 'heartRate';

/** A failed import: which step, which file (if any), what. Nothing is written when it is thrown. */
export class ImportError extends Error {
  constructor(
    readonly step: string,
    readonly file: string | null,
    readonly problem: string,
    /** Set where an input the user can give would let it through (the app asks for it). */
    readonly need?: ImportNeed,
  ) {
    super(`${step}${file ? ` (${file})` : ''}: ${problem}`);
    this.name = 'ImportError';
  }
}

/** A failure as plain data (crosses a worker boundary): an ImportError's parts, or 'import'. */
export function failureOf(e: unknown): {
  step: string;
  file: string | null;
  problem: string;
  need?: ImportNeed;
} {
  if (e instanceof ImportError)
    return { step: e.step, file: e.file, problem: e.problem, ...(e.need && { need: e.need }) };
  return { step: 'import', file: null, problem: String((e as Error)?.message ?? e) };
}

/**
 * Geometry checks before any voxel is allocated: dims are positive integers under the caps,
 * spacing finite and positive, the direction matrix finite and non-singular.
 */
export function checkGeometry(
  file: string,
  dims: readonly number[],
  spacing: readonly number[],
  direction: readonly number[],
  step = 'read',
): void {
  const fail = (p: string): never => {
    throw new ImportError(step, file, p);
  };
  dims.forEach((d, i) => {
    if (!Number.isInteger(d) || d < 1) fail(`dimension ${i} is ${d}, not a positive integer`);
    if (d > MAX_DIM) fail(`dimension ${i} is ${d}, over the ${MAX_DIM} allowed`);
  });
  const voxels = dims.slice(0, 3).reduce((a, b) => a * b, 1);
  if (voxels > MAX_VOXELS_PER_GRID)
    fail(`${voxels} voxels per volume, over ${MAX_VOXELS_PER_GRID}`);
  spacing.slice(0, 3).forEach((s, i) => {
    if (!Number.isFinite(s) || s <= 0) fail(`spacing ${i} is ${s}: finite and positive expected`);
  });
  if (direction.some((v) => !Number.isFinite(v))) fail('orientation has non-finite entries');
  const m = [
    direction[0]!,
    direction[1]!,
    direction[2]!,
    0,
    direction[3]!,
    direction[4]!,
    direction[5]!,
    0,
    direction[6]!,
    direction[7]!,
    direction[8]!,
    0,
    0,
    0,
    0,
    1,
  ];
  if (Math.abs(det3(m)) < 1e-6) fail('orientation matrix is singular');
}

/** voxelToWorld from origin, spacing and a row-major 3×3 direction (ITK's convention). */
export function affineOf(
  origin: readonly number[],
  spacing: readonly number[],
  dir: ArrayLike<number>,
) {
  const m: number[] = [];
  for (let r = 0; r < 3; r++) {
    for (let c = 0; c < 3; c++) m.push(dir[r * 3 + c]! * spacing[c]!);
    m.push(origin[r]!);
  }
  return [...m, 0, 0, 0, 1];
}

export function toItk(v: Volume): Image {
  const im = new Image(new ImageType(3, 'float32', 'Scalar', 1));
  const M = v.voxelToWorld;
  im.size = [...v.dims];
  im.spacing = [...v.spacing];
  im.origin = [M[3]!, M[7]!, M[11]!];
  const d = new Float64Array(9);
  for (let r = 0; r < 3; r++)
    for (let c = 0; c < 3; c++) d[r * 3 + c] = M[r * 4 + c]! / v.spacing[c]!;
  im.direction = d;
  im.data = v.data instanceof Float32Array ? v.data : Float32Array.from(v.data);
  return im;
}

/** An itk-wasm image (3D or 4D, any scalar type) → 3D volumes, one per 4th-dimension frame. */
export function fromItk(im: Image, file: string): Volume[] {
  const dim = im.imageType.dimension;
  if (im.imageType.components !== 1) throw new ImportError('read', file, 'multi-component pixels');
  if (dim < 2 || dim > 4) throw new ImportError('read', file, `${dim}-dimensional image`);
  const size = [...im.size, 1, 1].slice(0, 4);
  const spacing = [...im.spacing, 1, 1].slice(0, 3);
  const origin = [...im.origin, 0, 0].slice(0, 3);
  const n = dim;
  const dir3 = new Array<number>(9).fill(0);
  for (let r = 0; r < 3; r++)
    for (let c = 0; c < 3; c++)
      dir3[r * 3 + c] = r < n && c < n ? Number(im.direction[r * n + c]) : r === c ? 1 : 0;
  if (dim === 2) dir3[8] = 1;
  checkGeometry(file, size.slice(0, 3), spacing, dir3);
  const dims = size.slice(0, 3) as Dims;
  const per = dims[0] * dims[1] * dims[2];
  const data = im.data;
  if (!data || data.length !== per * size[3]!)
    throw new ImportError(
      'read',
      file,
      `pixel data holds ${data?.length ?? 0} values, not ${per * size[3]!}`,
    );
  // Frame by frame, each a view of the reader's buffer in its own type (a 16-bit cine stays two
  // bytes a voxel; nothing is expanded to float32 before it is windowed). 64-bit integers and
  // plain arrays are converted.
  const typed =
    ArrayBuffer.isView(data) && !(data instanceof BigInt64Array || data instanceof BigUint64Array);
  const out: Volume[] = [];
  for (let f = 0; f < size[3]!; f++) {
    let frame: Voxels;
    if (typed) frame = (data as Voxels).subarray(f * per, (f + 1) * per);
    else {
      frame = new Float32Array(per);
      for (let i = 0; i < per; i++) frame[i] = Number(data[f * per + i]);
    }
    out.push({
      dims,
      spacing: spacing as [number, number, number],
      voxelToWorld: affineOf(origin, spacing, dir3),
      data: frame,
    });
  }
  return out;
}

export const sameGrid = (a: Omit<Volume, 'data'>, b: Omit<Volume, 'data'>, tolMm = 1e-3) =>
  a.dims.every((d, i) => d === b.dims[i]) &&
  a.voxelToWorld.every((v, i) => Math.abs(v - b.voxelToWorld[i]!) <= tolMm);

export function gridOf(v: Omit<Volume, 'data'>) {
  return {
    dims: [...v.dims] as Dims,
    spacing: columnNorms(v.voxelToWorld),
    voxelToWorld: [...v.voxelToWorld],
  };
}
