/**
 * The thin-wall check of the segmentation's propagation on real data: Sunnybrook SCD0000101
 * (../shared/data/sunnybrook), whose experts drew the left ventricle's endocardium at end
 * diastole and end systole and its epicardium at end diastole. The myocardium between the two
 * end-diastolic contours is the label map given to the importer; its propagated end-systolic
 * myocardium is then checked on every slice the experts contoured at end systole:
 *
 * - the ring is closed: at the mask's 50 % level the slice's background, filled from its edges
 *   (4-connected), leaves a cavity enclosed by the wall, and it lies inside the experts' cavity;
 * - the cavity it encloses against the experts' end-systolic endocardium (Dice), beside the same
 *   for the end-diastolic mask left where it is ("unmoved").
 *
 * Sunnybrook draws no end-systolic epicardium, so the end-systolic truth is the endocardium: the
 * cavity's Dice stands for the myocardium's inner boundary.
 */
import { readdirSync, readFileSync } from 'node:fs';
import { join } from 'node:path';
import { invertAffine, transformPoint } from '../../app/shared/math/mat4.ts';
import { readDicomHeader, num, nums, tag } from '../../preprocess/import/dicomParse.ts';
import { folderFiles } from '../../preprocess/import/nodeIo.ts';
import type { Volume } from '../../preprocess/import/volume.ts';

type Polygon = [number, number][];

export interface ContouredCine {
  /** Phase index (0-based, in trigger-time order) of each contour set. */
  ed: number;
  es: number;
  /** Per grid slice k: the experts' polygons (pixel columns, rows) where drawn. */
  slices: Map<number, { edEndo?: Polygon; edEpi?: Polygon; esEndo?: Polygon }>;
}

const readPolygon = (file: string): Polygon =>
  readFileSync(file, 'utf8')
    .trim()
    .split('\n')
    .map((l) => l.trim().split(/\s+/).map(Number) as [number, number]);

/**
 * The contours of a Sunnybrook patient's folder, placed on the importer's MR grid by each
 * instance's own position (ImagePositionPatient) and phase (its rank by TriggerTime at its slice).
 */
export async function contouredCine(patientDir: string, grid: Volume): Promise<ContouredCine> {
  const files = await folderFiles(join(patientDir, 'dicom'));
  const toVoxel = invertAffine(grid.voxelToWorld);
  const byInstance = new Map<number, { k: number; t: number }>();
  for (const f of files) {
    const ds = (await readDicomHeader(f)).dataset;
    const ipp = nums(ds, tag(0x0020, 0x0032));
    const k = Math.round(transformPoint(toVoxel, [ipp[0]!, ipp[1]!, ipp[2]!])[2]!);
    byInstance.set(num(ds, tag(0x0020, 0x0013)), { k, t: num(ds, tag(0x0018, 0x1060)) });
  }
  const phaseOf = (instance: number) => {
    const me = byInstance.get(instance)!;
    return [...byInstance.values()].filter((v) => v.k === me.k && v.t < me.t).length;
  };
  const slices: ContouredCine['slices'] = new Map();
  const found: { kind: 'i' | 'o'; instance: number; poly: Polygon }[] = [];
  for (const kind of ['i', 'o'] as const) {
    const d = join(patientDir, 'contours', `${kind}-contours`);
    for (const name of readdirSync(d)) {
      const m = /IM-\d+-(\d+)-[io]contour/.exec(name);
      if (m) found.push({ kind, instance: Number(m[1]), poly: readPolygon(join(d, name)) });
    }
  }
  // End diastole is where the epicardium is drawn; end systole the other endocardium's phase.
  const ed = phaseOf(found.find((c) => c.kind === 'o')!.instance);
  const es = phaseOf(found.find((c) => c.kind === 'i' && phaseOf(c.instance) !== ed)!.instance);
  for (const c of found) {
    const { k } = byInstance.get(c.instance)!;
    const p = phaseOf(c.instance);
    const s = slices.get(k) ?? {};
    if (c.kind === 'o' && p === ed) s.edEpi = c.poly;
    else if (c.kind === 'i' && p === ed) s.edEndo = c.poly;
    else if (c.kind === 'i' && p === es) s.esEndo = c.poly;
    slices.set(k, s);
  }
  return { ed, es, slices };
}

/** Pixel centres (i, j) inside a polygon, even–odd, as a mask of one slice. */
function fill(poly: Polygon, X: number, Y: number): Uint8Array {
  const out = new Uint8Array(X * Y);
  for (let j = 0; j < Y; j++)
    for (let i = 0; i < X; i++) {
      let inside = false;
      for (let a = 0, b = poly.length - 1; a < poly.length; b = a++) {
        const [xa, ya] = poly[a]!,
          [xb, yb] = poly[b]!;
        if (ya > j !== yb > j && i < ((xb - xa) * (j - ya)) / (yb - ya) + xa) inside = !inside;
      }
      out[j * X + i] = +inside;
    }
  return out;
}

/** The end-diastolic label map: label `myo` between the two end-diastolic contours. */
export function edLabels(c: ContouredCine, grid: Volume, myo: number): Volume {
  const [X, Y, Z] = grid.dims;
  const data = new Uint8Array(X * Y * Z);
  for (const [k, s] of c.slices) {
    if (!s.edEpi || !s.edEndo || k < 0 || k >= Z) continue;
    const epi = fill(s.edEpi, X, Y),
      endo = fill(s.edEndo, X, Y);
    for (let i = 0; i < X * Y; i++) if (epi[i] && !endo[i]) data[k * X * Y + i] = myo;
  }
  return { ...grid, data };
}

export interface RingCheck {
  slice: number;
  closed: boolean;
  cavityDice: number;
}

/**
 * A soft myocardium (0–255) checked on each slice with an end-systolic endocardium that was
 * labelled at end diastole. `anyCavity`: closed where the ring encloses anything (another phase
 * than end systole), else only where what it encloses lies in the experts' end-systolic cavity.
 */
export function ringChecks(
  c: ContouredCine,
  myo: Uint8Array,
  grid: Volume,
  anyCavity = false,
): RingCheck[] {
  const [X, Y] = grid.dims;
  const rows: RingCheck[] = [];
  for (const [k, s] of [...c.slices].sort((a, b) => a[0] - b[0])) {
    if (!s.esEndo || !s.edEpi) continue;
    const truth = fill(s.esEndo, X, Y);
    const wall = (i: number) => myo[k * X * Y + i]! >= 128;
    // The background reached from the slice's edge through the pixels the wall leaves free;
    // what it cannot reach is enclosed by the ring: the cavity (none where the ring is open).
    const outside = new Uint8Array(X * Y);
    const stack: number[] = [];
    for (let i = 0; i < X * Y; i++) {
      const x = i % X,
        y = (i / X) | 0;
      if ((x === 0 || y === 0 || x === X - 1 || y === Y - 1) && !wall(i)) {
        outside[i] = 1;
        stack.push(i);
      }
    }
    while (stack.length) {
      const i = stack.pop()!;
      const x = i % X;
      for (const n of [x > 0 ? i - 1 : -1, x < X - 1 ? i + 1 : -1, i - X, i + X]) {
        if (n < 0 || n >= X * Y || outside[n] || wall(n)) continue;
        outside[n] = 1;
        stack.push(n);
      }
    }
    const cavity = Uint8Array.from(outside, (o, i) => +(!o && !wall(i)));
    // Closed: the ring holds a cavity where the experts drew one.
    let closed = false;
    for (let i = 0; i < X * Y && !closed; i++)
      if (cavity[i] && (anyCavity || truth[i])) closed = true;
    let a = 0,
      b = 0,
      ab = 0;
    for (let i = 0; i < X * Y; i++) {
      a += cavity[i]!;
      b += truth[i]!;
      ab += cavity[i]! & truth[i]!;
    }
    rows.push({ slice: k, closed, cavityDice: a + b ? (2 * ab) / (a + b) : 1 });
  }
  return rows;
}
