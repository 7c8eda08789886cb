/**
 * Registration with @itk-wasm/elastix: rigid Mattes mutual information of the ultrasound to the
 * MR (multi-resolution, adaptive stochastic gradient descent), and B-spline registration of the
 * end-diastolic MR phase to each other phase, whose transform carries the masks (bspline.ts).
 *
 * Hard inputs are refused before elastix sees them (constant or empty volumes, volumes too thin
 * for the pyramid, no overlap after initialisation), and a result is checked after (finite, not
 * wildly far from where it started, most of the ultrasound inside the MR, its metric no worse
 * than its start's): the importer reports the step instead of writing NaN or a transform that
 * throws the ultrasound across the room. A whole sequence, and its first phase's start (the
 * identity or usInit.ts's search, a guess refused), is registerSequence.ts's.
 */
import { invertAffine, multiply, transformPoint } from '../../app/shared/math/mat4.ts';
import { stats } from './filters.ts';
import { bsplineTransform, resampleFieldsThrough, type BsplineTransform } from './bspline.ts';
import type { ItkBackend, ParameterMap } from './io.ts';
import { ImportError, toItk, type Volume } from './volume.ts';

export interface RigidSetting {
  name: string;
  resolutions: number;
  iterations: number;
  /** Spatial samples per iteration (the sampling of the fixed image). */
  samples: number;
  bins: number;
  /**
   * elastix's image pyramid: 'smoothing' (Gaussian at full size, the default) or 'recursive'
   * (smoothed and downsampled: cheaper to build, coarser levels sample fewer voxels).
   */
  pyramid?: 'smoothing' | 'recursive';
}

/** The rows of the accuracy-versus-time table (npm run bench:import); 'default' is the importer's. */
export const RIGID_SETTINGS: readonly RigidSetting[] = [
  { name: 'quick', resolutions: 1, iterations: 100, samples: 1000, bins: 32 },
  { name: 'default', resolutions: 2, iterations: 100, samples: 1000, bins: 24 },
  { name: 'bins-16', resolutions: 2, iterations: 100, samples: 1000, bins: 16 },
  { name: 'bins-64', resolutions: 2, iterations: 100, samples: 1000, bins: 64 },
  { name: 'samples-4000', resolutions: 2, iterations: 100, samples: 4000, bins: 24 },
  { name: 'balanced', resolutions: 3, iterations: 200, samples: 2000, bins: 32 },
  {
    name: 'recursive',
    resolutions: 2,
    iterations: 100,
    samples: 1000,
    bins: 24,
    pyramid: 'recursive',
  },
  {
    name: 'balanced-recursive',
    resolutions: 3,
    iterations: 200,
    samples: 2000,
    bins: 32,
    pyramid: 'recursive',
  },
  { name: 'fine', resolutions: 3, iterations: 400, samples: 5000, bins: 32 },
];
export const DEFAULT_RIGID = 'default';
/** Per-phase refinement starts at the end-diastolic result: fewer levels are enough. */
export const PER_PHASE_RIGID: RigidSetting = {
  name: 'per-phase',
  resolutions: 1,
  iterations: 150,
  samples: 2000,
  bins: 32,
};

export interface BsplineSetting {
  name: string;
  gridMm: number;
  resolutions: number;
  iterations: number;
  samples: number;
}
export const DEFAULT_BSPLINE: BsplineSetting = {
  name: 'bspline-12mm',
  gridMm: 12,
  resolutions: 2,
  iterations: 200,
  samples: 2048,
};

/** Limits of a believable rigid correction from the initial alignment. */
export const MAX_SHIFT_MM = 40;
export const MAX_ROTATION_DEG = 30;

async function parameterMap(
  itk: ItkBackend,
  kind: 'rigid' | 'bspline',
  resolutions: number,
  gridMm?: number,
) {
  const pm = await itk.defaultParameterMap(kind, {
    numberOfResolutions: resolutions,
    ...(gridMm ? { finalGridSpacing: gridMm } : {}),
  });
  return { ...pm };
}

async function runElastix(
  itk: ItkBackend,
  step: string,
  file: string | null,
  pm: ParameterMap,
  fixed: Volume,
  moving: Volume,
) {
  try {
    return await itk.elastix([pm], toItk(fixed), toItk(moving));
  } catch (e) {
    const msg = String((e as Error).message ?? e)
      .replace(/\s+/g, ' ')
      .slice(0, 300);
    throw new ImportError(step, file, `elastix failed: ${msg}`);
  }
}

/** elastix's EulerTransform (θx, θy, θz, t; centre c): y = Rz·Rx·Ry·(x − c) + c + t. */
export function eulerToMatrix(p: readonly number[], c: readonly number[]): number[] {
  const [ax, ay, az, tx, ty, tz] = p as [number, number, number, number, number, number];
  const [cx, sx, cy, sy, cz, sz] = [
    Math.cos(ax),
    Math.sin(ax),
    Math.cos(ay),
    Math.sin(ay),
    Math.cos(az),
    Math.sin(az),
  ];
  const Rx = [1, 0, 0, 0, cx, -sx, 0, sx, cx];
  const Ry = [cy, 0, sy, 0, 1, 0, -sy, 0, cy];
  const Rz = [cz, -sz, 0, sz, cz, 0, 0, 0, 1];
  const mul = (A: number[], B: number[]) =>
    [0, 1, 2].flatMap((r) =>
      [0, 1, 2].map(
        (k) => A[r * 3]! * B[k]! + A[r * 3 + 1]! * B[3 + k]! + A[r * 3 + 2]! * B[6 + k]!,
      ),
    );
  const R = mul(mul(Rz, Rx), Ry);
  const t = [tx, ty, tz].map(
    (ti, r) => ti + c[r]! - (R[r * 3]! * c[0]! + R[r * 3 + 1]! * c[1]! + R[r * 3 + 2]! * c[2]!),
  );
  return [
    R[0]!,
    R[1]!,
    R[2]!,
    t[0]!,
    R[3]!,
    R[4]!,
    R[5]!,
    t[1]!,
    R[6]!,
    R[7]!,
    R[8]!,
    t[2]!,
    0,
    0,
    0,
    1,
  ];
}

/** Fraction of the volume's box (sampled on a 6³ lattice) that lands inside the other's box. */
export function overlapFraction(a: Volume, aToB: readonly number[], b: Volume): number {
  const toBVoxel = multiply(invertAffine(b.voxelToWorld), multiply(aToB, a.voxelToWorld));
  let inside = 0,
    n = 0;
  for (let i = 0; i < 6; i++)
    for (let j = 0; j < 6; j++)
      for (let k = 0; k < 6; k++) {
        const p = [
          ((i + 0.5) / 6) * (a.dims[0] - 1),
          ((j + 0.5) / 6) * (a.dims[1] - 1),
          ((k + 0.5) / 6) * (a.dims[2] - 1),
        ] as const;
        const q = transformPoint(toBVoxel, p);
        n++;
        if (q.every((x, ax) => x >= 0 && x <= b.dims[ax]! - 1)) inside++;
      }
  return inside / n;
}

function checkRegistrable(
  step: string,
  file: string | null,
  v: Volume,
  what: string,
  resolutions: number,
) {
  const s = stats(v);
  if (!s.finite) throw new ImportError(step, file, `${what} has non-finite voxels`);
  if (!(s.std > 1e-6 * Math.max(1, Math.abs(s.max))))
    throw new ImportError(
      step,
      file,
      `${what} is constant (or empty after the threshold): nothing to register`,
    );
  const need = 2 ** (resolutions - 1) * 4;
  const thin = v.dims.findIndex((d) => d < need);
  if (thin >= 0)
    throw new ImportError(
      step,
      file,
      `${what} is ${v.dims[thin]} voxel(s) thick along axis ${thin}; ${resolutions}-level registration needs at least ${need}`,
    );
}

export interface RigidResult {
  usToMr: number[];
  seconds: number;
  /** The correction found on top of the initial transform: mm and degrees. */
  shiftMm: number;
  rotationDeg: number;
}

/**
 * Rigid US → MR: `us` is the prepared ultrasound (fixed: its field of view is what is sampled),
 * `mr` the MR phase (moving), `init` the US → MR transform to start from.
 */
export async function registerRigid(
  itk: ItkBackend,
  us: Volume,
  mr: Volume,
  init: readonly number[],
  setting: RigidSetting,
  file: string | null = null,
): Promise<RigidResult> {
  const step = 'register ultrasound to MR';
  checkRegistrable(step, file, us, 'the ultrasound volume', setting.resolutions);
  checkRegistrable(step, file, mr, 'the MR volume', setting.resolutions);
  const overlap = overlapFraction(us, init, mr);
  if (overlap < 0.2)
    throw new ImportError(
      step,
      file,
      `the volumes do not overlap after initialisation (${(overlap * 100).toFixed(0)} % of the ultrasound field of view lies in the MR volume, 20 % needed)`,
    );
  // Express the ultrasound in the MR frame through the initial transform; elastix then finds the
  // remaining correction E (US' → MR), and US → MR = E · init.
  const fixed: Volume = { ...us, voxelToWorld: multiply(init, us.voxelToWorld) };
  const pm = await parameterMap(itk, 'rigid', setting.resolutions);
  Object.assign(pm, {
    Metric: ['AdvancedMattesMutualInformation'],
    NumberOfHistogramBins: [String(setting.bins)],
    NumberOfSpatialSamples: [String(setting.samples)],
    MaximumNumberOfIterations: [String(setting.iterations)],
    WriteResultImage: ['false'],
    ResampleInterpolator: ['FinalLinearInterpolator'],
    FinalBSplineInterpolationOrder: ['1'],
    AutomaticTransformInitialization: ['false'],
    ...(setting.pyramid === 'recursive' && {
      FixedImagePyramid: ['FixedRecursiveImagePyramid'],
      MovingImagePyramid: ['MovingRecursiveImagePyramid'],
    }),
  });
  const t0 = performance.now();
  const r = await runElastix(itk, step, file, pm, fixed, mr);
  const seconds = (performance.now() - t0) / 1000;
  const tp = r[0]!;
  const p = (tp.TransformParameters ?? []).map(Number);
  const c = (tp.CenterOfRotationPoint ?? []).map(Number);
  if (p.length !== 6 || c.length !== 3 || [...p, ...c].some((x) => !Number.isFinite(x)))
    throw new ImportError(step, file, 'registration returned non-finite parameters');
  const E = eulerToMatrix(p, c);
  const usToMr = multiply(E, init);
  // How far the correction moved the ultrasound's centre, and by what angle.
  const centre = transformPoint(fixed.voxelToWorld, [
    (us.dims[0] - 1) / 2,
    (us.dims[1] - 1) / 2,
    (us.dims[2] - 1) / 2,
  ]);
  const moved = transformPoint(E, centre);
  const shiftMm = Math.hypot(moved[0] - centre[0], moved[1] - centre[1], moved[2] - centre[2]);
  const rotationDeg =
    (Math.acos(Math.min(1, Math.max(-1, (E[0]! + E[5]! + E[10]! - 1) / 2))) * 180) / Math.PI;
  if (!usToMr.every(Number.isFinite))
    throw new ImportError(step, file, 'registration returned a non-finite transform');
  if (shiftMm > MAX_SHIFT_MM || rotationDeg > MAX_ROTATION_DEG)
    throw new ImportError(
      step,
      file,
      `registration diverged (it moved the ultrasound ${shiftMm.toFixed(0)} mm and ${rotationDeg.toFixed(0)}°, limits ${MAX_SHIFT_MM} mm and ${MAX_ROTATION_DEG}°): check the initial alignment`,
    );
  return { usToMr, seconds, shiftMm, rotationDeg };
}

/** A registered ultrasound's share of its field of view inside the MR, at least (else refused). */
export const MIN_RESULT_OVERLAP = 0.5;

/** Ultrasound below this (of 255, after windowing) is background: cropped away before registering. */
export const US_THRESHOLD = 100;

/**
 * B-spline registration of the end-diastolic MR (moving) to phase k (fixed), then the
 * end-diastolic structures carried onto phase k through it as signed distances (`distances`:
 * the end-diastolic label map's, one per structure, mm, negative inside; distance.ts): all
 * structures warped in one pass (bspline.ts evaluates elastix's transform), each read back with
 * its boundary where φ = 0, so thin walls stay closed wherever the warp keeps them apart.
 */
export async function propagateMasks(
  itk: ItkBackend,
  edMr: Volume,
  phaseMr: Volume,
  distances: { grid: Volume; fields: readonly Float32Array[] },
  setting: BsplineSetting = DEFAULT_BSPLINE,
): Promise<{ distances: Float32Array[]; transform: BsplineTransform; seconds: number }> {
  const step = 'propagate segmentation';
  checkRegistrable(step, null, phaseMr, 'the MR phase', setting.resolutions);
  const pm = await parameterMap(itk, 'bspline', setting.resolutions, setting.gridMm);
  Object.assign(pm, {
    Metric: ['AdvancedMattesMutualInformation'],
    Registration: ['MultiResolutionRegistration'],
    NumberOfHistogramBins: ['32'],
    ASGDParameterEstimationMethod: ['DisplacementDistribution'],
    NumberOfSpatialSamples: [String(setting.samples)],
    MaximumNumberOfIterations: [String(setting.iterations)],
    WriteResultImage: ['false'],
  });
  const t0 = performance.now();
  const tp = await runElastix(itk, step, null, pm, phaseMr, edMr);
  const transform = bsplineTransform(tp);
  const warped = resampleFieldsThrough(
    transform,
    distances.grid,
    distances.fields,
    phaseMr,
    OUTSIDE_MM,
  );
  return { distances: warped, transform, seconds: (performance.now() - t0) / 1000 };
}

/** What a structure's signed distance reads where the warp leads off the end-diastolic grid. */
const OUTSIDE_MM = 1e4;
