/**
 * The MR's heart rate, the data's or the user's, never made up (issue 34, item 4): a 4D image
 * file's time step over its frames (a cine spans one R-R interval: bpm = 60 / (frames × step)),
 * read from the header before any voxel; a DICOM cine's HeartRate (0018,1088), else its
 * NominalInterval (0018,1062), else its evenly spaced trigger times (estimated, and said so);
 * else the user's (`--bpm N`, the import panel's "Heart rate" field). Where there is none the
 * import is refused with `need: 'heartRate'`, so the app asks for it.
 */
import { HEART_RATE_BPM, isValid } from '../../app/shared/schema/fields.ts';
import type { FrameStep, Header } from './header.ts';
import { ImportError } from './volume.ts';

/** Where the user's rate and the files' differ by more than this fraction, the log says so. */
export const RATE_DISAGREEMENT = 0.1;
/** Trigger times are evenly spaced where every step is within this fraction of the median. */
const EVEN_STEP = 0.1;
/** …or within this many ms (scanners round trigger times to the millisecond or so). */
const EVEN_STEP_MS = 2;

const SECONDS: Record<'s' | 'ms' | 'us', number> = { s: 1, ms: 1e-3, us: 1e-6 };

/** A rate derived from a float32 step (0.0375 s is 0.03750000149): to 0.01 bpm. */
const round = (bpm: number) => Math.round(bpm * 100) / 100;
const fmt = (x: number) => String(+x.toPrecision(4));
const RANGE = `${HEART_RATE_BPM.min}–${HEART_RATE_BPM.max} bpm`;

/** A rate the files gave, and where it was read (for the log). */
export interface OwnRate {
  bpm: number;
  from: string;
}

/** The refusal where no file of the MR carries a rate and none was given. */
export function noHeartRate(file: string | null, why: string): ImportError {
  return new ImportError(
    'read MR',
    file,
    `no heart rate in the MR's files (${why}): give the patient's heart rate — --bpm N on the command line, or the import panel's "Heart rate" field`,
    'heartRate',
  );
}

/** The user's rate, refused where it is out of range (before any voxel is read). */
export function checkGivenRate(given: number | undefined): void {
  if (given !== undefined && !isValid(HEART_RATE_BPM, given))
    throw new ImportError('read MR', null, `heart rate ${given} bpm is out of range (${RANGE})`);
}

/**
 * The rate of an MR given as image files, from their headers: one 4D file's time step. Null
 * where the files have none (3D files, one per phase; a step of unknown unit) and the user gave
 * one; refused where they have none and the user gave none, or where the step spans more or
 * less than one cardiac cycle (an arterial-spin-labelling series, say) and the user gave none.
 */
export function imageRate(
  files: readonly { name: string; header: Header }[],
  given: number | undefined,
  warnings: string[],
): OwnRate | null {
  const only = files.length === 1 ? files[0]! : null;
  const frames = only?.header.size[3] ?? 0;
  const none = (file: string | null, why: string) => {
    if (given !== undefined) return null;
    throw noHeartRate(file, why);
  };
  if (!only)
    return none(null, `${files.length} files, one per phase: there is no time step between them`);
  if (frames < 2) return none(only.name, 'one 3D volume: no frames to time');
  const step = only.header.frameStep;
  if (!step) return none(only.name, `its header gives no time step between its ${frames} frames`);
  const seconds = stepSeconds(step, frames);
  if (typeof seconds === 'string') {
    if (given !== undefined) warnings.push(`${only.name}: ${seconds}; the given ${given} bpm used`);
    return none(only.name, seconds);
  }
  if (seconds.note) warnings.push(`${only.name}: ${seconds.note}`);
  const dt = seconds.s;
  const bpm = round(60 / (frames * dt));
  const what = `its time step ${fmt(dt)} s (${step.field}) × ${frames} frames`;
  if (isValid(HEART_RATE_BPM, bpm)) return { bpm, from: `${only.name}'s ${what}` };
  const span = `${what} span ${fmt(frames * dt)} s (${fmt(bpm)} bpm), not one cardiac cycle (a cine spans one R-R interval: ${RANGE})`;
  if (given !== undefined) {
    warnings.push(`${only.name}: ${span}: imported as a cine at the given ${given} bpm`);
    return null;
  }
  throw new ImportError(
    'read MR',
    only.name,
    `${span} — not a cardiac cine? --bpm N (the import panel's "Heart rate") imports it anyway as a cine of N bpm`,
    'heartRate',
  );
}

/**
 * A step in seconds, or why it cannot be (a string): its unit unknown, or a unitless step
 * (MetaImage) that gives a rate in range as seconds and as milliseconds alike, or as neither.
 */
function stepSeconds(step: FrameStep, frames: number): { s: number; note?: string } | string {
  const { value, unit, field } = step;
  if (unit === null) return `${field} (${fmt(value)}) has no time unit`;
  if (unit !== 'either') return { s: value * SECONDS[unit] };
  const fits = (['s', 'ms'] as const).filter((u) =>
    isValid(HEART_RATE_BPM, 60 / (frames * value * SECONDS[u])),
  );
  const as = (u: 's' | 'ms') => `${fmt(round(60 / (frames * value * SECONDS[u])))} bpm`;
  if (fits.length !== 1)
    return `${field} (${fmt(value)}) has no unit, and as seconds (${as('s')}) and as milliseconds (${as('ms')}) it gives ${fits.length ? 'a heart rate in range both ways' : 'no heart rate in range'}`;
  const u = fits[0]!,
    other = u === 's' ? 'ms' : 's';
  return {
    s: value * SECONDS[u],
    note: `${field} ${fmt(value)} has no unit: read as ${u === 's' ? 'seconds' : 'milliseconds'} (as ${other === 's' ? 'seconds' : 'milliseconds'} it would give ${as(other)})`,
  };
}

/** What a DICOM cine's tags say of its timing, the first slice's first where they differ. */
export interface DicomTiming {
  /** HeartRate (0018,1088) where it is in range. */
  heartRate: number | null;
  /** NominalInterval (0018,1062), the R-R interval in ms (NaN where absent or 0). */
  nominalMs: number[];
  /** The first slice's trigger times (0018,1060), ms, in phase order. */
  triggerMs: number[];
}

/**
 * A DICOM cine's rate: HeartRate, else NominalInterval, else (where the user gave none) ≥ 3
 * evenly spaced trigger times (R-R ≈ phases × the median step: estimated, and warned). Null
 * where the user's stands alone; refused where there is none at all.
 */
export function dicomRate(
  dir: string,
  t: DicomTiming,
  given: number | undefined,
  warnings: string[],
): OwnRate | null {
  if (t.heartRate !== null) return { bpm: t.heartRate, from: 'its HeartRate (0018,1088)' };
  const rr = t.nominalMs.find((x) => Number.isFinite(x) && x > 0);
  if (rr !== undefined && isValid(HEART_RATE_BPM, round(60_000 / rr)))
    return { bpm: round(60_000 / rr), from: `its NominalInterval (0018,1062) of ${fmt(rr)} ms` };
  if (given !== undefined) return null;
  const estimate = triggerRate(t.triggerMs, warnings);
  if (estimate) return estimate;
  throw noHeartRate(
    dir,
    `no HeartRate (0018,1088), no NominalInterval (0018,1062), and no 3 or more evenly spaced trigger times (0018,1060)`,
  );
}

/** R-R ≈ phases × the median step of evenly spaced trigger times (≥ 3), warned as estimated. */
function triggerRate(tt: readonly number[], warnings: string[]): OwnRate | null {
  if (tt.length < 3 || tt.some((x) => !Number.isFinite(x))) return null;
  const steps = tt.slice(1).map((x, k) => x - tt[k]!);
  const median = [...steps].sort((a, b) => a - b)[Math.floor(steps.length / 2)]!;
  if (
    !(median > 0) ||
    steps.some((s) => Math.abs(s - median) > Math.max(EVEN_STEP_MS, EVEN_STEP * median))
  )
    return null;
  const bpm = round(60_000 / (tt.length * median));
  if (!isValid(HEART_RATE_BPM, bpm)) return null;
  warnings.push(
    `no HeartRate (0018,1088) nor NominalInterval (0018,1062): the heart rate is estimated from the trigger times, ${tt.length} phases ${fmt(median)} ms apart (R-R ≈ ${fmt(tt.length * median)} ms, ${bpm} bpm) — give the patient's (--bpm N) where it differs`,
  );
  return { bpm, from: 'its trigger times (estimated)' };
}

/**
 * The import's rate: the files' where they have one, the user's where they differ by more than
 * RATE_DISAGREEMENT (both named in the log) or where the files have none.
 */
export function chooseRate(
  own: OwnRate | null,
  given: number | undefined,
  warnings: string[],
): number {
  if (!own) {
    if (given === undefined) throw noHeartRate(null, 'none of them carries one');
    return given;
  }
  if (given !== undefined && Math.abs(given - own.bpm) > RATE_DISAGREEMENT * own.bpm) {
    warnings.push(
      `the given heart rate (${given} bpm) differs from the MR's own (${own.bpm} bpm, from ${own.from}) by over ${RATE_DISAGREEMENT * 100} %: ${given} bpm used`,
    );
    return given;
  }
  return own.bpm;
}
