/**
 * The phantom's analytic anatomy: an adult-sized beating heart in a chest, in world millimetres
 * (DICOM LPS: +x patient left, +y posterior, +z superior). Every structure is a closed-form
 * region, so any voxel grid (MR, ultrasound, a test probe) samples the same truth.
 *
 * Sizes are chosen from adult reference values: LV end-diastolic volume ≈ 130 mL with an
 * ejection fraction ≈ 60 %, wall 9 → 13 mm in systole at constant myocardial volume (the
 * myocardium is incompressible), atria that fill while the ventricles eject, a secundum ASD in
 * the interatrial septum, and the venae cavae entering the right atrium.
 *
 * The septum moves as a real one does (the amplitudes are ours, chosen from the literature's
 * orders of magnitude): in ventricular systole the atrioventricular plane descends towards the
 * apex and drags the atria and their septum SEPTUM_SHIFT_MM = 5 mm along the LV axis (about a
 * third of a normal adult's mitral annular excursion, 12–15 mm); the septum rocks SEPTUM_ROCK_DEG
 * = 7° about its antero-posterior axis; and the defect, an ellipse (minor/major 0.8, its major
 * axis supero-inferior), grows by ASD_GROWTH = 20 % in diameter (44 % in area) as the atria fill,
 * largest at end-systole — 3D echocardiography reports 30–50 % changes of ASD area over the cycle,
 * largest in ventricular systole (Handke et al., Eur J Echocardiogr 2001). `asdDiameterMm` is the
 * major diameter at end-diastole, the smallest of the cycle.
 */
import { contraction } from './cardiacCycle.ts';
import { cross, normalize, type Vec3 } from '../math/vec3.ts';
import type { RimId } from '../schema/rims.ts';
import { septalAxes } from '../plan/septalFrame.ts';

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
  /**
   * Where the defect sits: 'central' (the fossa ovalis, rims all round) or 'aortic'
   * (anterosuperior, towards the aortic root: a deficient aortic rim).
   */
  asdPosition?: AsdPosition;
}
export const ASD_POSITIONS = ['central', 'aortic'] as const;
export type AsdPosition = (typeof ASD_POSITIONS)[number];

export const DEFAULT_HEART: HeartOptions = { asdDiameterMm: 18, edvMl: 130, esvMl: 52 };

// Fixed geometry (mm).
const LV_BASE: Vec3 = [8, 0, 5];
const LV_AXIS = normalize([0.6, -0.45, -0.65]); // base → apex: left, anterior, inferior
const RV_OFFSET = normalize([-0.8, -0.55, 0.15]); // from LV centre towards the right and front
const LA_CENTER: Vec3 = [12, 30, 30];
const RA_CENTER: Vec3 = [-14, 22, 27];
const LA_AXES: Vec3 = [24, 20, 22];
const RA_AXES: Vec3 = [24, 22, 26];
export const SEPTUM_HALF = 2; // interatrial septum 4 mm thick
export const SEPTUM_SHIFT_MM = 5;
export const SEPTUM_ROCK_DEG = 7;
export const ASD_GROWTH = 0.2;
export const ASD_MINOR_RATIO = 0.8;
/** The defect's centre from the septum's mid-point at end-diastole, in its (superior, anterior) axes, mm. */
const ASD_OFFSET: Record<AsdPosition, readonly [number, number]> = {
  central: [-3.05, -4.5],
  aortic: [-2, 2.5],
};
/** Venae cavae: capsules [x, y, z, radius] from the vein towards its orifice in the right atrium. */
const SVC: readonly (readonly [number, number, number, number])[] = [
  [-27, 30, 100, 9],
  [-24, 26, 48, 9],
];
const IVC: readonly (readonly [number, number, number, number])[] = [
  [-18, 27, -40, 11],
  [-19, 24, 4, 11],
];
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
  /** The septum and its defect at this phase. */
  readonly septum: Septum;
  /** Analytic LV cavity volume, mL. */
  readonly lvVolumeMl: number;
}

/** The interatrial septum and its defect at one time of the cycle (world mm, LPS). */
export interface Septum {
  /** Unit normal, right atrium → left atrium. */
  normal: Vec3;
  /** The defect's centre, in the septum's mid-plane. */
  center: Vec3;
  /** The septum's mid-point (halfway between the atria's centres). */
  mid: Vec3;
  /** In-plane unit axes: towards the head (the projection of +z) and normal × superior (anterior). */
  superior: Vec3;
  anterior: Vec3;
  /** The defect's diameters: the major along `superior`, the minor along `anterior`. */
  asdMajorMm: number;
  asdMinorMm: number;
  laCenter: Vec3;
  raCenter: Vec3;
}

const N0 = normalize([
  LA_CENTER[0] - RA_CENTER[0],
  LA_CENTER[1] - RA_CENTER[1],
  LA_CENTER[2] - RA_CENTER[2],
]);

/** Rotate v about the unit axis k by angle a (Rodrigues). */
function rotateAbout(v: Vec3, k: Vec3, a: number): Vec3 {
  const c = Math.cos(a),
    s = Math.sin(a);
  const kxv = cross(k, v);
  const kv = k[0] * v[0] + k[1] * v[1] + k[2] * v[2];
  return [0, 1, 2].map((i) => v[i]! * c + kxv[i]! * s + k[i]! * kv * (1 - c)) as unknown as Vec3;
}

export function septumAt(t: number, opts: HeartOptions = DEFAULT_HEART): Septum {
  const c = contraction(t);
  const shift: Vec3 = [
    LV_AXIS[0] * SEPTUM_SHIFT_MM * c,
    LV_AXIS[1] * SEPTUM_SHIFT_MM * c,
    LV_AXIS[2] * SEPTUM_SHIFT_MM * c,
  ];
  const laCenter: Vec3 = [
    LA_CENTER[0] + shift[0],
    LA_CENTER[1] + shift[1],
    LA_CENTER[2] + shift[2],
  ];
  const raCenter: Vec3 = [
    RA_CENTER[0] + shift[0],
    RA_CENTER[1] + shift[1],
    RA_CENTER[2] + shift[2],
  ];
  const mid: Vec3 = [0, 1, 2].map((i) => (laCenter[i]! + raCenter[i]!) / 2) as unknown as Vec3;
  // Rocking about the septum's antero-posterior axis (in-plane, horizontal).
  const rockAxis = septalAxes(N0).anterior;
  const normal = normalize(rotateAbout(N0, rockAxis, (SEPTUM_ROCK_DEG * Math.PI * c) / 180));
  const { superior, anterior } = septalAxes(normal);
  const [du, dv] = ASD_OFFSET[opts.asdPosition ?? 'central'];
  const center: Vec3 = [0, 1, 2].map(
    (i) => mid[i]! + du * superior[i]! + dv * anterior[i]!,
  ) as unknown as Vec3;
  const major = opts.asdDiameterMm * (1 + ASD_GROWTH * c);
  return {
    normal,
    center,
    mid,
    superior,
    anterior,
    asdMajorMm: major,
    asdMinorMm: major * ASD_MINOR_RATIO,
    laCenter,
    raCenter,
  };
}

/** Distance from a chain of capsules [x, y, z, r] (negative inside). */
function capsuleDistance(
  chain: readonly (readonly [number, number, number, number])[],
  x: number,
  y: number,
  z: number,
): number {
  let best = Infinity;
  for (let i = 0; i + 1 < chain.length; i++) {
    const p = chain[i]!,
      q = chain[i + 1]!;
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
}

/** The points a rim is measured towards, at end-diastole (world mm): where the septum meets them. */
export const RIM_LANDMARKS: Record<RimId, Vec3> = {
  aorta: [-2.6, -3.2, 32],
  svc: [-18.5, 26.5, 52],
  ivc: [-13, 24.5, 2],
  avValves: LV_BASE,
  posterior: [-1, 52, 25],
};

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
  const sep = septumAt(t, opts);
  const n = sep.normal;
  const [mx, my, mz] = sep.mid;
  const [hx, hy, hz] = sep.center;
  const [ux_, uy_, uz_] = sep.superior;
  const [vx_, vy_, vz_] = sep.anterior;
  const laC = sep.laCenter,
    raC = sep.raCenter;
  const ea = sep.asdMajorMm / 2,
    eb = sep.asdMinorMm / 2;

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
  const aortaDistance = (x: number, y: number, z: number) => capsuleDistance(AORTA, x, y, z);

  function label(x: number, y: number, z: number): LabelId {
    // Chest: elliptic cylinder, lungs either side of the mediastinum.
    const bxn = x / 160,
      byn = (y - 10) / 115;
    if (bxn * bxn + byn * byn > 1) return Label.air;
    if (inLvShape(x, y, z, cx, cy, cz, a, b, 0)) return Label.lvBlood;
    if (inLvShape(x, y, z, Cx, Cy, Cz, A, B, 1.5)) return Label.lvMyocardium;
    const dAo = aortaDistance(x, y, z);
    if (dAo <= 0) return Label.aortaBlood;
    // The aortic root's wall parts it from the atria (the septum's aortic rim ends at it).
    if (dAo <= WALL) return Label.wall;
    const side = (x - mx) * n[0] + (y - my) * n[1] + (z - mz) * n[2]; // > 0: LA side
    const inLa = inEllipsoid(x, y, z, laC, la, 0);
    const inRa = inEllipsoid(x, y, z, raC, rAx, 0);
    if (inLa && side > SEPTUM_HALF) return Label.laBlood;
    if (inRa && side < -SEPTUM_HALF) return Label.raBlood;
    if ((inLa || inRa) && Math.abs(side) <= SEPTUM_HALF) {
      // In the septal slab: the hole is an elliptic cylinder along the septal normal.
      const px = x - hx,
        py = y - hy,
        pz = z - hz;
      const pu = (px * ux_ + py * uy_ + pz * uz_) / ea,
        pv = (px * vx_ + py * vy_ + pz * vz_) / eb;
      return pu * pu + pv * pv <= 1 ? Label.asdBlood : Label.wall;
    }
    if (capsuleDistance(SVC, x, y, z) <= 0 || capsuleDistance(IVC, x, y, z) <= 0)
      return Label.raBlood;
    const inRv = inLvShape(x, y, z, rcx, rcy, rcz, ra, rb, 0);
    if (inRv) return Label.rvBlood;
    if (inEllipsoid(x, y, z, laC, la, WALL) || inEllipsoid(x, y, z, raC, rAx, WALL))
      return Label.wall;
    if (capsuleDistance(SVC, x, y, z) <= WALL || capsuleDistance(IVC, x, y, z) <= WALL)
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
      raCenter: raC,
    },
    septum: sep,
    lvVolumeMl: V,
  };
}
