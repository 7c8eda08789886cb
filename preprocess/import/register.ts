/**
 * Registration with @itk-wasm/elastix: rigid Mattes mutual information of the ultrasound to the
 * MR (multi-resolution, adaptive stochastic gradient descent), and B-spline registration of the
 * end-diastolic MR phase to each other phase, whose transform carries the masks (bspline.ts).
 *
 * Hard inputs are refused before elastix sees them (constant or empty volumes, volumes too thin
 * for the pyramid, no overlap after initialisation), and a result is checked after (finite, not
 * wildly far from where it started, most of the ultrasound inside the MR, its metric no worse
 * than its start's): the importer reports the step instead of writing NaN or a transform that
 * throws the ultrasound across the room. Without a given start, the first phase starts from the
 * best of the identity and a centres-aligned rotation search (usInit.ts): an echo stored in its
 * own frame registers too.
 */
import { invertAffine, multiply, transformPoint } from '../../app/shared/math/mat4.ts';
import { median3, stats, thresholdAndCrop } from './filters.ts';
import { bsplineTransform, resampleFieldsThrough, type BsplineTransform } from './bspline.ts';
import type { ItkBackend, ParameterMap } from './io.ts';
import { ImportError, toItk, type Volume } from './volume.ts';
import { alignmentScore, rankOf, startingAlignments } from './usInit.ts';

const given0 = (us: Volume, mr: Volume, m: readonly number[]) => {
  const sc = alignmentScore(us, mr, m);
  return { ...sc, rank: rankOf(sc) };
};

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

/**
 * The first ultrasound phase registered from the best starting alignment (usInit.ts): the given
 * one only where `init` is given; else the identity (files in one frame) when it overlaps and
 * scores best, and otherwise the centres-aligned search's best few too, each refined, the best
 * result kept. A result is plausible when most of the ultrasound lies in the MR and its metric
 * is no worse than where it started; none plausible is refused with what to do.
 */
async function registerFirst(
  itk: ItkBackend,
  us: Volume,
  mr: Volume,
  init: readonly number[] | null,
  setting: RigidSetting,
): Promise<RigidResult & { start: string }> {
  const step = 'register ultrasound to MR';
  const file = 'ultrasound phase 0';
  const starts = init
    ? [{ usToMr: [...init], ...given0(us, mr, init), label: 'the given start' }]
    : startingAlignments(us, mr);
  // The given start (the identity: files already in one frame, the common case) is refined
  // first wherever it overlaps enough to register, whatever the coarse score says; then the
  // search's best, while one could still beat the best result.
  const given = starts.findIndex((c) => c.label === 'the given start' && c.overlap >= 0.2);
  const ordered = given >= 0 ? [starts[given]!, ...starts.filter((_, i) => i !== given)] : starts;
  const tries = ordered.slice(0, init ? 1 : SEARCH_TRIES);
  let best: (RigidResult & { start: string; rank: number }) | null = null;
  const plausible: { usToMr: number[]; rank: number; start: string }[] = [];
  const problems: string[] = [];
  const searched = () => plausible.filter((p) => p.start !== 'the given start').length;
  for (const [i, c] of tries.entries()) {
    // The others only while one could still beat the best result — and, where the best comes
    // from the search, until a second search result can say whether it is the only fit.
    const settled = best && (best.start === 'the given start' || searched() >= 2);
    if (best && settled && best.rank >= c.rank && i > 0) break;
    try {
      const r = await registerRigid(itk, us, mr, c.usToMr, setting, file);
      const sc = alignmentScore(us, mr, r.usToMr);
      const overlap = overlapFraction(us, r.usToMr, mr);
      if (overlap < MIN_RESULT_OVERLAP || rankOf(sc) < c.rank * 0.98) {
        problems.push(
          `from ${c.label}: ${overlap < MIN_RESULT_OVERLAP ? `only ${(overlap * 100).toFixed(0)} % of the ultrasound lies in the MR` : 'the metric fell'}`,
        );
        continue;
      }
      plausible.push({ usToMr: r.usToMr, rank: rankOf(sc), start: c.label });
      if (!best || rankOf(sc) > best.rank) best = { ...r, start: c.label, rank: rankOf(sc) };
    } catch (e) {
      if (!(e instanceof ImportError) || tries.length === 1) throw e;
      problems.push(`from ${c.label}: ${e.problem}`);
    }
  }
  const redo =
    'give a starting alignment (--us-init <file of the 4×4 ultrasound → MR matrix>, or move it into place in the app)';
  if (!best)
    throw new ImportError(
      step,
      file,
      `no plausible alignment of the ultrasound to the MR (${problems.join('; ') || 'no start overlaps the MR'}): ${redo}`,
    );
  // A pose the search found is kept only where it is the one fit: another, elsewhere, that
  // fits about as well means the metric cannot tell them apart (a partial cone over a whole
  // heart), and keeping either would be a guess that could sit centimetres from the truth.
  if (best.start !== 'the given start') {
    const centre = usCentre(us);
    const at = (m: readonly number[]) => transformPoint(m, centre);
    // Rivals: the other results, and the search's other starts (refined locally, not by
    // elastix: a start that already fits about as well elsewhere is a rival too).
    const others = [
      ...plausible,
      ...starts.filter((c) => c.label !== 'the given start').map((c) => ({ ...c, start: c.label })),
    ];
    const rival = others.find(
      (p) =>
        p.rank >= best!.rank * AMBIGUOUS_RANK &&
        Math.hypot(...at(p.usToMr).map((x, k) => x - at(best!.usToMr)[k]!)) > AMBIGUOUS_MM,
    );
    if (rival)
      throw new ImportError(
        step,
        file,
        `the ultrasound's own frame does not place it on the MR, and the search found alignments ${Math.hypot(...at(rival.usToMr).map((x, k) => x - at(best!.usToMr)[k]!)).toFixed(0)} mm apart that fit about equally (${best.start}; ${rival.start}): ${redo}`,
      );
  }
  return best;
}

/** Search starts refined by elastix at most (each a rigid registration). */
const SEARCH_TRIES = 4;
/** Two plausible results this far apart (the cone's centre, mm)… */
const AMBIGUOUS_MM = 15;
/**
 * …and the second within this share of the best's score: the search cannot choose. On the
 * default phantom a wrong pose 76 mm off led its runner-up (89 mm away) by 7 %: a margin
 * under 10 % is no evidence.
 */
const AMBIGUOUS_RANK = 0.9;

/** The centre of a volume's grid, world mm. */
function usCentre(v: Volume): [number, number, number] {
  return transformPoint(v.voxelToWorld, [
    (v.dims[0] - 1) / 2,
    (v.dims[1] - 1) / 2,
    (v.dims[2] - 1) / 2,
  ]);
}

/** Ultrasound below this (of 255, after windowing) is background: cropped away before registering. */
export const US_THRESHOLD = 100;

/**
 * The importer's ultrasound → MR registration of a whole sequence: each ultrasound phase
 * (windowed to 0–255) median-filtered and cropped to what is above US_THRESHOLD, the first
 * registered to its nearest MR phase (in the R-R interval) with the chosen rigid setting from
 * `init`, every later one refined from the first's result with PER_PHASE_RIGID. The demo study
 * is registered by this same function.
 */
export async function registerUltrasound(
  itk: ItkBackend,
  us: readonly Volume[],
  /** The MR phases, or a function making phase k when asked (the importer keeps them 8-bit). */
  mr: readonly Volume[] | ((k: number) => Volume),
  o: {
    usTimes: readonly number[];
    mrTimes: readonly number[];
    init?: readonly number[];
    rigid?: RigidSetting;
    onPhase?: (done: number) => void;
  },
): Promise<{ usToMr: number[][]; seconds: number; start: string }> {
  const setting = o.rigid ?? RIGID_SETTINGS.find((s) => s.name === DEFAULT_RIGID)!;
  const mrAt = typeof mr === 'function' ? mr : (k: number) => mr[k]!;
  const prepared = us.map((v, j) => {
    const crop = thresholdAndCrop(median3(v), US_THRESHOLD);
    if (!crop)
      throw new ImportError(
        'register ultrasound to MR',
        `ultrasound phase ${j}`,
        `nothing above the threshold ${US_THRESHOLD}/255: the volume is empty or constant`,
      );
    return crop;
  });
  const nearestMr = (t: number) => {
    let best = 0;
    for (let k = 0; k < o.mrTimes.length; k++) {
      const d = (x: number) => Math.min(Math.abs(x - t), 1 - Math.abs(x - t));
      if (d(o.mrTimes[k]!) < d(o.mrTimes[best]!)) best = k;
    }
    return best;
  };
  const first = await registerFirst(
    itk,
    prepared[0]!,
    mrAt(nearestMr(o.usTimes[0]!)),
    o.init ?? null,
    setting,
  );
  const usToMr = [first.usToMr];
  let seconds = first.seconds;
  o.onPhase?.(1);
  for (let j = 1; j < us.length; j++) {
    const r = await registerRigid(
      itk,
      prepared[j]!,
      mrAt(nearestMr(o.usTimes[j]!)),
      first.usToMr,
      PER_PHASE_RIGID,
      `ultrasound phase ${j}`,
    );
    usToMr.push(r.usToMr);
    seconds += r.seconds;
    o.onPhase?.(j + 1);
  }
  return { usToMr, seconds, start: first.start };
}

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
