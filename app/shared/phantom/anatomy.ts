/**
 * The phantom's analytic anatomy: an adult-sized beating heart in a chest, in world millimetres
 * (DICOM LPS: +x patient left, +y posterior, +z superior). Every structure is a closed-form
 * region, so any voxel grid (MR, ultrasound, a test probe) samples the same truth.
 *
 * Sizes are chosen from adult reference values: LV end-diastolic volume ≈ 130 mL with an
 * ejection fraction ≈ 60 %, wall 9 → 13 mm in systole at constant myocardial volume (the
 * myocardium is incompressible), atria that fill while the ventricles eject, a secundum ASD in
 * the interatrial septum.
 */
import { contraction } from './cardiacCycle.ts';
import { normalize, type Vec3 } from '../math/mat4.ts';

export const Label = {
  air: 0,
  lung: 1,
  chestWall: 2,
  mediastinum: 3,
  lvBlood: 4,
  lvMyocardium: 5,
  rvBlood: 6,
  laBlood: 7,
  raBlood: 8,
  aortaBlood: 9,
  wall: 10,
  asdBlood: 11,
} as const;
export type LabelId = (typeof Label)[keyof typeof Label];
export const LABEL_COUNT = 12;

export interface HeartOptions {
  /** Diameter of the secundum atrial septal defect, mm (0 = intact septum). */
  asdDiameterMm: number;
  /** LV end-diastolic volume, mL. */
  edvMl: number;
  /** LV end-systolic volume, mL. */
  esvMl: number;
}

export const DEFAULT_HEART: HeartOptions = { asdDiameterMm: 18, edvMl: 130, esvMl: 52 };

// Fixed geometry (mm).
const LV_BASE: Vec3 = [8, 0, 5];
const LV_AXIS = normalize([0.6, -0.45, -0.65]); // base → apex: left, anterior, inferior
const RV_OFFSET = normalize([-0.8, -0.55, 0.15]); // from LV centre towards the right and front
const LA_CENTER: Vec3 = [12, 30, 30];
const RA_CENTER: Vec3 = [-14, 22, 27];
const LA_AXES: Vec3 = [24, 20, 22];
const RA_AXES: Vec3 = [24, 22, 26];
const SEPTUM_HALF = 2; // interatrial septum 4 mm thick
const WALL = 2.5; // atrial, RV and aortic walls
const AORTA: readonly (readonly [number, number, number, number])[] = [
  // x, y, z, radius: a chain of capsules from the LV outflow over the arch to the descending aorta
  [0, -2, 10, 13],
  [-6, -4, 58, 14],
  [-2, 18, 74, 13],
  [6, 45, 66, 12],
  [10, 66, 40, 11],
  [12, 68, -70, 11],
];
/** Fraction of the ellipsoid's semi-axis between its centre and the LV base plane. */
const BASE_OFFSET = 0.2;
/** Volume of an ellipsoid truncated at −BASE_OFFSET·a, over π·a·b². */
const TRUNC = 2 / 3 + BASE_OFFSET - BASE_OFFSET ** 3 / 3;
const MYO_VOLUME_ML = 130;

export interface Heart {
  readonly t: number;
  readonly contraction: number;
  /** Label of the point (x, y, z) in mm. */
  label(x: number, y: number, z: number): LabelId;
  /** Landmarks at this phase, mm. */
  readonly landmarks: Record<
    'lvApex' | 'mitralCenter' | 'asdCenter' | 'aorticRoot' | 'raCenter',
    Vec3
  >;
  /** Septal plane unit normal (RA → LA) and the ASD's centre and radius. */
  readonly septum: { normal: Vec3; center: Vec3; asdRadius: number };
  /** Analytic LV cavity volume, mL. */
  readonly lvVolumeMl: number;
}

export function createHeart(t: number, opts: HeartOptions = DEFAULT_HEART): Heart {
  const c = contraction(t);
  const V = opts.edvMl - c * (opts.edvMl - opts.esvMl); // mL
  // LV cavity: long semi-axis shortens 12 %, short axis from the volume.
  const a = 72 * (1 - 0.12 * c);
  const b = Math.sqrt((V * 1000) / (TRUNC * Math.PI * a));
  // Myocardium: outer ellipsoid holding cavity + constant muscle volume.
  const A = a + 7 + 3 * c;
  const B = Math.sqrt(((V + MYO_VOLUME_ML) * 1000) / (TRUNC * Math.PI * A));
  const [ux, uy, uz] = LV_AXIS;
  const [bx, by, bz] = LV_BASE;
  const cx = bx + ux * BASE_OFFSET * a,
    cy = by + uy * BASE_OFFSET * a,
    cz = bz + uz * BASE_OFFSET * a;
  const Cx = bx + ux * BASE_OFFSET * A,
    Cy = by + uy * BASE_OFFSET * A,
    Cz = bz + uz * BASE_OFFSET * A;
  // RV: a larger ellipsoid to the right-front of the LV, the LV wall carved out of it.
  const ra = 0.9 * A,
    rb = 1.05 * B + 4 * (1 - c);
  const rvShift = 0.62 * B + 6;
  const rcx = Cx + RV_OFFSET[0] * rvShift,
    rcy = Cy + RV_OFFSET[1] * rvShift,
    rcz = Cz + RV_OFFSET[2] * rvShift;
  // Atria fill during ventricular systole.
  const s = 1 + 0.13 * c;
  const la = [LA_AXES[0] * s, LA_AXES[1] * s, LA_AXES[2] * s];
  const rAx = [RA_AXES[0] * s, RA_AXES[1] * s, RA_AXES[2] * s];
  const n = normalize([
    LA_CENTER[0] - RA_CENTER[0],
    LA_CENTER[1] - RA_CENTER[1],
    LA_CENTER[2] - RA_CENTER[2],
  ]);
  const mx = (LA_CENTER[0] + RA_CENTER[0]) / 2,
    my = (LA_CENTER[1] + RA_CENTER[1]) / 2,
    mz = (LA_CENTER[2] + RA_CENTER[2]) / 2;
  const asdR = opts.asdDiameterMm / 2;
  // Secundum ASD: in the fossa ovalis, a little posterior-inferior of the septum's centre.
  const hx = mx,
    hy = my + 2,
    hz = mz - 3;

  const inEllipsoid = (
    x: number,
    y: number,
    z: number,
    e: Vec3,
    ax: readonly number[],
    grow: number,
  ) => {
    const dx = (x - e[0]) / (ax[0]! + grow),
      dy = (y - e[1]) / (ax[1]! + grow),
      dz = (z - e[2]) / (ax[2]! + grow);
    return dx * dx + dy * dy + dz * dz <= 1;
  };
  /** Inside an ellipsoid of revolution about the LV axis, beyond the base plane. */
  const inLvShape = (
    x: number,
    y: number,
    z: number,
    ox: number,
    oy: number,
    oz: number,
    la_: number,
    lb: number,
    baseGrow: number,
  ) => {
    const sAx = (x - bx) * ux + (y - by) * uy + (z - bz) * uz;
    if (sAx < -baseGrow) return false;
    const px = x - ox,
      py = y - oy,
      pz = z - oz;
    const along = px * ux + py * uy + pz * uz;
    const r2 = px * px + py * py + pz * pz - along * along;
    return (along * along) / (la_ * la_) + r2 / (lb * lb) <= 1;
  };
  const aortaDistance = (x: number, y: number, z: number) => {
    let best = Infinity;
    for (let i = 0; i + 1 < AORTA.length; i++) {
      const p = AORTA[i]!,
        q = AORTA[i + 1]!;
      const dx = q[0] - p[0],
        dy = q[1] - p[1],
        dz = q[2] - p[2];
      const wx = x - p[0],
        wy = y - p[1],
        wz = z - p[2];
      const h = Math.min(
        1,
        Math.max(0, (wx * dx + wy * dy + wz * dz) / (dx * dx + dy * dy + dz * dz)),
      );
      const d = Math.hypot(wx - dx * h, wy - dy * h, wz - dz * h) - (p[3] + (q[3] - p[3]) * h);
      if (d < best) best = d;
    }
    return best;
  };

  function label(x: number, y: number, z: number): LabelId {
    // Chest: elliptic cylinder, lungs either side of the mediastinum.
    const bxn = x / 160,
      byn = (y - 10) / 115;
    if (bxn * bxn + byn * byn > 1) return Label.air;
    if (inLvShape(x, y, z, cx, cy, cz, a, b, 0)) return Label.lvBlood;
    if (inLvShape(x, y, z, Cx, Cy, Cz, A, B, 1.5)) return Label.lvMyocardium;
    const dAo = aortaDistance(x, y, z);
    if (dAo <= 0) return Label.aortaBlood;
    const side = (x - mx) * n[0] + (y - my) * n[1] + (z - mz) * n[2]; // > 0: LA side
    const inLa = inEllipsoid(x, y, z, LA_CENTER, la, 0);
    const inRa = inEllipsoid(x, y, z, RA_CENTER, rAx, 0);
    if (inLa && side > SEPTUM_HALF) return Label.laBlood;
    if (inRa && side < -SEPTUM_HALF) return Label.raBlood;
    if ((inLa || inRa) && Math.abs(side) <= SEPTUM_HALF) {
      // In the septal slab: the hole is a cylinder along the septal normal.
      const px = x - hx,
        py = y - hy,
        pz = z - hz;
      const along = px * n[0] + py * n[1] + pz * n[2];
      const r2 = px * px + py * py + pz * pz - along * along;
      return r2 <= asdR * asdR ? Label.asdBlood : Label.wall;
    }
    const inRv = inLvShape(x, y, z, rcx, rcy, rcz, ra, rb, 0);
    if (inRv) return Label.rvBlood;
    if (dAo <= WALL) return Label.wall;
    if (inEllipsoid(x, y, z, LA_CENTER, la, WALL) || inEllipsoid(x, y, z, RA_CENTER, rAx, WALL))
      return Label.wall;
    if (inLvShape(x, y, z, rcx, rcy, rcz, ra + WALL, rb + WALL, WALL)) return Label.wall;
    // Outside the heart: mediastinal fat, else lung or chest wall.
    const mdx = x / 78,
      mdy = (y - 15) / 80,
      mdz = (z - 5) / 120;
    if (mdx * mdx + mdy * mdy + mdz * mdz <= 1) return Label.mediastinum;
    const lx = (Math.abs(x) - 92) / 62,
      ly = (y - 15) / 85,
      lz = (z - 10) / 140;
    return lx * lx + ly * ly + lz * lz <= 1 ? Label.lung : Label.chestWall;
  }

  const apexDist = a * (1 + BASE_OFFSET);
  return {
    t,
    contraction: c,
    label,
    landmarks: {
      lvApex: [bx + ux * apexDist, by + uy * apexDist, bz + uz * apexDist],
      mitralCenter: [bx, by, bz],
      asdCenter: [hx, hy, hz],
      aorticRoot: [AORTA[0]![0], AORTA[0]![1], AORTA[0]![2]],
      raCenter: RA_CENTER,
    },
    septum: { normal: n, center: [hx, hy, hz], asdRadius: asdR },
    lvVolumeMl: V,
  };
}
