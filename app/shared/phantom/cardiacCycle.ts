/**
 * Timing of the phantom's cardiac cycle, t ∈ [0, 1) as a fraction of the R-R interval with
 * end-diastole (the R wave) at t = 0. Returns ventricular contraction c(t) ∈ [0, 1]:
 * 0 at end-diastole, 1 at end-systole. The shape follows the Wiggers diagram: ejection to
 * t ≈ 0.35, rapid filling, diastasis, atrial kick before the next R wave.
 */
export const END_SYSTOLE = 0.35;

const smooth = (a: number, b: number, x: number) => {
  const s = Math.min(1, Math.max(0, (x - a) / (b - a)));
  return 0.5 - 0.5 * Math.cos(Math.PI * s);
};

export function contraction(t: number): number {
  const x = ((t % 1) + 1) % 1;
  if (x <= END_SYSTOLE) return smooth(0, END_SYSTOLE, x);
  if (x <= 0.6) return 1 - 0.75 * smooth(END_SYSTOLE, 0.6, x); // rapid filling: 1 → 0.25
  if (x <= 0.82) return 0.25 - 0.1 * smooth(0.6, 0.82, x); // diastasis: 0.25 → 0.15
  return 0.15 - 0.15 * smooth(0.82, 1, x); // atrial kick: 0.15 → 0
}
