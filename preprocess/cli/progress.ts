/** The CLIs' progress bar on stderr: the step, the percentage, the time so far and an ETA. */
export function progressBar(): (step: string, fraction: number) => void {
  const t0 = performance.now();
  let last = '';
  return (step, f) => {
    const el = (performance.now() - t0) / 1000;
    const eta = f > 0.02 ? (el / f) * (1 - f) : NaN;
    const w = 30;
    const line = `[${'#'.repeat(Math.round(f * w)).padEnd(w, '.')}] ${(f * 100).toFixed(0).padStart(3)}%  ${step.padEnd(24)} ${el.toFixed(0)} s${Number.isFinite(eta) ? `, ETA ${eta.toFixed(0)} s` : ''}`;
    if (line !== last) process.stderr.write(`\r${line}`);
    last = line;
  };
}
