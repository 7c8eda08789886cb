/**
 * The importer's ultrasound → MR registration of a whole sequence (`registerUltrasound`), and
 * its first phase's start: the given one, or the best of usInit.ts's search, each refined by
 * register.ts's rigid registration, the result kept only where it is plausible and, for a
 * search's, the one fit (a rival elsewhere scoring about as well is refused as ambiguous).
 */
import { transformPoint } from '../../app/shared/math/mat4.ts';
import { median3, thresholdAndCrop } from './filters.ts';
import type { ItkBackend } from './io.ts';
import {
  DEFAULT_RIGID,
  MIN_RESULT_OVERLAP,
  overlapFraction,
  PER_PHASE_RIGID,
  registerRigid,
  RIGID_SETTINGS,
  US_THRESHOLD,
  type RigidResult,
  type RigidSetting,
} from './register.ts';
import { alignmentScore, rankOf, startingAlignments } from './usInit.ts';
import { ImportError, type Volume } from './volume.ts';

const given0 = (us: Volume, mr: Volume, m: readonly number[]) => {
  const sc = alignmentScore(us, mr, m);
  return { ...sc, rank: rankOf(sc) };
};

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
