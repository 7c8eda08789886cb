/**
 * elastix's cubic B-spline transform, evaluated here (as ITK's BSplineTransform does), so the
 * end-diastolic labels are carried to a phase in one pass — every structure's mask linearly
 * interpolated at once from the label map, which is the linear interpolation of each binary
 * mask — instead of one transformix call per structure. tests/node/import.test.ts checks it
 * against transformix on an oblique grid.
 */
import { invertAffine } from '../../app/shared/math/mat4.ts';
import type { ParameterMap } from './io.ts';
import { ImportError, type Volume } from './volume.ts';

export interface BsplineTransform {
  /** p (world mm, fixed image) → T(p) (moving image), in place. */
  apply(p: Float64Array): void;
}

const num = (m: ParameterMap, k: string, n: number): number[] => {
  const v = (m[k] ?? []).map(Number);
  if (v.length !== n || v.some((x) => !Number.isFinite(x)))
    throw new ImportError('propagate segmentation', null, `transform field ${k} is malformed`);
  return v;
};

/** The cubic B-spline kernel β³(u). */
const b3 = (u: number) => {
  const a = Math.abs(u);
  return a < 1 ? (4 - 6 * a * a + 3 * a * a * a) / 6 : a < 2 ? (2 - a) ** 3 / 6 : 0;
};

export function bsplineTransform(tp: ParameterMap[]): BsplineTransform {
  if (tp.length !== 1 || tp[0]!.Transform?.[0] !== 'BSplineTransform')
    throw new ImportError('propagate segmentation', null, 'expected one BSplineTransform');
  const m = tp[0]!;
  if ((m.BSplineTransformSplineOrder?.[0] ?? '3') !== '3')
    throw new ImportError('propagate segmentation', null, 'only cubic B-splines are supported');
  const size = num(m, 'GridSize', 3);
  const spacing = num(m, 'GridSpacing', 3);
  const origin = num(m, 'GridOrigin', 3);
  // elastix writes direction matrices column by column.
  const g = num(m, 'GridDirection', 9);
  const toGrid = invertAffine([
    g[0]! * spacing[0]!,
    g[3]! * spacing[1]!,
    g[6]! * spacing[2]!,
    origin[0]!,
    g[1]! * spacing[0]!,
    g[4]! * spacing[1]!,
    g[7]! * spacing[2]!,
    origin[1]!,
    g[2]! * spacing[0]!,
    g[5]! * spacing[1]!,
    g[8]! * spacing[2]!,
    origin[2]!,
    0,
    0,
    0,
    1,
  ]);
  const [nx, ny, nz] = size as [number, number, number];
  const n = nx * ny * nz;
  const c = Float64Array.from(m.TransformParameters ?? [], Number);
  if (c.length !== 3 * n || c.some((x) => !Number.isFinite(x)))
    throw new ImportError('propagate segmentation', null, 'B-spline coefficients are malformed');
  const wx = new Float64Array(4),
    wy = new Float64Array(4),
    wz = new Float64Array(4);
  return {
    apply(p) {
      const x = p[0]!,
        y = p[1]!,
        z = p[2]!;
      const gi = toGrid[0]! * x + toGrid[1]! * y + toGrid[2]! * z + toGrid[3]!;
      const gj = toGrid[4]! * x + toGrid[5]! * y + toGrid[6]! * z + toGrid[7]!;
      const gk = toGrid[8]! * x + toGrid[9]! * y + toGrid[10]! * z + toGrid[11]!;
      // ITK's valid region for a cubic spline: the 4³ support inside the grid; else identity.
      if (!(gi >= 1 && gi < nx - 2 && gj >= 1 && gj < ny - 2 && gk >= 1 && gk < nz - 2)) return;
      const si = Math.floor(gi - 1),
        sj = Math.floor(gj - 1),
        sk = Math.floor(gk - 1);
      for (let t = 0; t < 4; t++) {
        wx[t] = b3(gi - si - t);
        wy[t] = b3(gj - sj - t);
        wz[t] = b3(gk - sk - t);
      }
      let dx = 0,
        dy = 0,
        dz = 0;
      for (let k = 0; k < 4; k++)
        for (let j = 0; j < 4; j++) {
          const w = wz[k]! * wy[j]!;
          const row = ((sk + k) * ny + sj + j) * nx + si;
          for (let i = 0; i < 4; i++) {
            const wi = w * wx[i]!,
              q = row + i;
            dx += wi * c[q]!;
            dy += wi * c[n + q]!;
            dz += wi * c[2 * n + q]!;
          }
        }
      p[0] = x + dx;
      p[1] = y + dy;
      p[2] = z + dz;
    },
  };
}

/**
 * Every voxel of `fixed`'s grid mapped through T into `moving`'s: `visit(o, corners, weights)`
 * with the output index and the 8 trilinear neighbours (clamped at the edges, as ITK's linear
 * interpolator inside [−½, size − ½)) and their weights; voxels that land outside are not visited.
 */
function sampleThrough(
  t: BsplineTransform,
  moving: Pick<Volume, 'dims' | 'voxelToWorld'>,
  fixed: Pick<Volume, 'dims' | 'voxelToWorld'>,
  visit: (o: number, corners: Int32Array, weights: Float64Array) => void,
) {
  const [X, Y, Z] = fixed.dims;
  const [mx, my, mz] = moving.dims;
  const f = fixed.voxelToWorld;
  const toMoving = invertAffine(moving.voxelToWorld);
  const p = new Float64Array(3);
  const corners = new Int32Array(8),
    weights = new Float64Array(8);
  const clamp = (v: number, hi: number) => (v < 0 ? 0 : v > hi ? hi : v);
  for (let z = 0, o = 0; z < Z; z++)
    for (let y = 0; y < Y; y++)
      for (let x = 0; x < X; x++, o++) {
        p[0] = f[0]! * x + f[1]! * y + f[2]! * z + f[3]!;
        p[1] = f[4]! * x + f[5]! * y + f[6]! * z + f[7]!;
        p[2] = f[8]! * x + f[9]! * y + f[10]! * z + f[11]!;
        t.apply(p);
        const ci =
          toMoving[0]! * p[0]! + toMoving[1]! * p[1]! + toMoving[2]! * p[2]! + toMoving[3]!;
        const cj =
          toMoving[4]! * p[0]! + toMoving[5]! * p[1]! + toMoving[6]! * p[2]! + toMoving[7]!;
        const ck =
          toMoving[8]! * p[0]! + toMoving[9]! * p[1]! + toMoving[10]! * p[2]! + toMoving[11]!;
        if (!(
          ci >= -0.5 &&
          ci < mx - 0.5 &&
          cj >= -0.5 &&
          cj < my - 0.5 &&
          ck >= -0.5 &&
          ck < mz - 0.5
        ))
          continue;
        const i0 = Math.floor(ci),
          j0 = Math.floor(cj),
          k0 = Math.floor(ck);
        const fi = ci - i0,
          fj = cj - j0,
          fk = ck - k0;
        for (let c = 0; c < 8; c++) {
          const di = c & 1,
            dj = (c >> 1) & 1,
            dk = c >> 2;
          weights[c] = (di ? fi : 1 - fi) * (dj ? fj : 1 - fj) * (dk ? fk : 1 - fk);
          corners[c] =
            (clamp(k0 + dk, mz - 1) * my + clamp(j0 + dj, my - 1)) * mx + clamp(i0 + di, mx - 1);
        }
        visit(o, corners, weights);
      }
}

/**
 * Resample `moving` onto the grid of `fixed` through T: out(p) = moving(T(p)), trilinear as ITK's
 * linear interpolator (inside [−½, size − ½) with the neighbours clamped; 0 outside).
 * `channels` > 1 treats `moving` as a label map 1…channels and returns each label's mask so
 * interpolated (values 0–1), from one pass.
 */
export function resampleThrough(
  t: BsplineTransform,
  moving: Volume,
  fixed: Volume,
  channels = 0,
): Float32Array[] {
  const md = moving.data;
  const size = fixed.dims[0] * fixed.dims[1] * fixed.dims[2];
  const outs = Array.from({ length: Math.max(1, channels) }, () => new Float32Array(size));
  sampleThrough(t, moving, fixed, (o, corners, weights) => {
    for (let c = 0; c < 8; c++) {
      const w = weights[c]!;
      if (w === 0) continue;
      const v = md[corners[c]!]!;
      if (channels === 0) outs[0]![o]! += w * v;
      else if (v >= 1 && v <= channels) outs[v - 1]![o]! += w;
    }
  });
  return outs;
}

/**
 * Several fields on `moving`'s grid (signed distances) resampled onto `fixed`'s through T in one
 * pass, trilinear; where T leads outside the moving grid a field reads `outside`.
 */
export function resampleFieldsThrough(
  t: BsplineTransform,
  moving: Pick<Volume, 'dims' | 'voxelToWorld'>,
  fields: readonly Float32Array[],
  fixed: Pick<Volume, 'dims' | 'voxelToWorld'>,
  outside: number,
): Float32Array[] {
  const size = fixed.dims[0] * fixed.dims[1] * fixed.dims[2];
  const outs = fields.map(() => new Float32Array(size).fill(outside));
  sampleThrough(t, moving, fixed, (o, corners, weights) => {
    for (let f = 0; f < fields.length; f++) {
      const src = fields[f]!;
      let acc = 0;
      for (let c = 0; c < 8; c++) acc += weights[c]! * src[corners[c]!]!;
      outs[f]![o] = acc;
    }
  });
  return outs;
}
