/**
 * The beating heart is a clock, not a stream of writes: from the playback record and the
 * (shared) time, every peer computes the same phase position. Pure.
 */
export type PlaybackMode = 'cyclic' | 'pingpong';

export interface Playback {
  playing: boolean;
  bpm: number;
  /** Continuous MR phase position in [0, N) at anchorTime. */
  phaseAtAnchor: number;
  /** Clock time (ms) of the anchor. */
  anchorTime: number;
  mode: PlaybackMode;
}

/** Continuous MR phase position in [0, n) at time nowMs. */
export function phasePosition(pb: Playback, nowMs: number, n: number): number {
  if (n <= 1) return 0;
  const start = ((pb.phaseAtAnchor % n) + n) % n;
  if (!pb.playing) return start;
  // One R-R interval plays all n phases: n · bpm / 60 phases per second.
  const advanced = ((nowMs - pb.anchorTime) / 1000) * (pb.bpm / 60) * n;
  if (pb.mode === 'cyclic') return (((start + advanced) % n) + n) % n;
  // Ping-pong 0 → n−1 → 0 (as the seed renderer plays): period 2(n − 1) phase steps.
  const period = 2 * (n - 1);
  const u = (((start + advanced) % period) + period) % period;
  return u <= n - 1 ? u : period - u;
}

export interface PhasePair {
  k0: number;
  k1: number;
  /** Weight of k1, 0 when not interpolating. */
  frac: number;
}

/** Bracketing MR phases of a continuous position. */
export function mrPhases(
  pos: number,
  n: number,
  mode: PlaybackMode,
  interpolate: boolean,
): PhasePair {
  const k0 = Math.min(n - 1, Math.max(0, Math.floor(pos)));
  if (!interpolate) return { k0, k1: k0, frac: 0 };
  const k1 = mode === 'cyclic' ? (k0 + 1) % n : Math.min(n - 1, k0 + 1);
  return { k0, k1, frac: k1 === k0 ? 0 : pos - k0 };
}

/** Fraction of the R-R interval shown at a phase pair, from the MR phase times (cyclic). */
export function cycleTime(pair: PhasePair, times: readonly number[]): number {
  const t0 = times[pair.k0]!;
  let t1 = times[pair.k1]!;
  if (t1 < t0) t1 += 1;
  return (t0 + (t1 - t0) * pair.frac) % 1;
}

/**
 * The ultrasound volumes bracketing cycle time t by their own phase times (cyclic): the 14 US
 * volumes follow the 20 MR phases by time, not by index.
 */
export function usPhases(t: number, times: readonly number[], interpolate: boolean): PhasePair {
  const n = times.length;
  let j0 = n - 1;
  for (let j = 0; j < n; j++) if (times[j]! <= t) j0 = j;
  const j1 = (j0 + 1) % n;
  const a = times[j0]!;
  let b = times[j1]!;
  let tt = t;
  if (b <= a) b += 1;
  if (tt < a) tt += 1;
  if (!interpolate || n === 1) return { k0: j0, k1: j0, frac: 0 };
  return { k0: j0, k1: j1, frac: Math.min(1, Math.max(0, (tt - a) / (b - a))) };
}
