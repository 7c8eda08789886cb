/**
 * One knob for the long budgets (fuzz sessions, kill -9 cycles, sampled shader variants), as
 * Yjs's repetition time: ATRIUM_TEST_BUDGET multiplies each loop's default count. `npm test`
 * runs budget 1; `npm run test:extensive` runs budget 10, every loop's full count.
 *
 * Sampled loops draw from the run's seed (ATRIUM_TEST_SEED, chosen and printed by
 * vitest.config.ts when not given), so successive runs cover different samples and a failing
 * one is rerun exactly with the seed it printed.
 */
import { createRng } from '../../app/shared/phantom/rng.ts';

export const TEST_BUDGET = (() => {
  const b = Number(process.env.ATRIUM_TEST_BUDGET ?? 1);
  if (!Number.isFinite(b) || b <= 0)
    throw new Error(
      `ATRIUM_TEST_BUDGET must be a positive number, not ${process.env.ATRIUM_TEST_BUDGET}`,
    );
  return b;
})();

/** The run's seed for sampled loops (a 32-bit integer). */
export const TEST_SEED = (() => {
  const s = Number(process.env.ATRIUM_TEST_SEED ?? 1);
  return Number.isInteger(s) ? s >>> 0 : 1;
})();

/** A loop's count at this budget: `base` at budget 1, never more than `full`, at least 1. */
export function budgeted(base: number, full = Infinity): number {
  return Math.max(1, Math.min(full, Math.round(base * TEST_BUDGET)));
}

/** `k` distinct items of `items` drawn with the run's seed (all of them when k ≥ length). */
export function sample<T>(items: readonly T[], k: number, seed = TEST_SEED): T[] {
  if (k >= items.length) return [...items];
  const rand = createRng(seed);
  const a = [...items];
  for (let i = 0; i < k; i++) {
    const j = i + Math.floor(rand() * (a.length - i));
    [a[i], a[j]] = [a[j]!, a[i]!];
  }
  return a.slice(0, k);
}
