/**
 * Synthetic ECG for one R-R interval starting at the R wave: P, Q, R, S, T as Gaussians
 * (after McSharry et al., IEEE TBME 2003, "A dynamical model for generating synthetic ECG").
 * Amplitudes in mV; durations scale with √RR for the QT interval (Bazett).
 */
export function syntheticEcg(heartRateBpm: number, sampleRateHz = 500): number[] {
  const rr = 60 / heartRateBpm;
  const n = Math.round(rr * sampleRateHz);
  const qt = Math.sqrt(rr);
  const waves: [number, number, number][] = [
    // [centre (s, relative to R), width (s), amplitude (mV)]
    [-0.16, 0.025, 0.15], // P
    [-0.025, 0.01, -0.12], // Q
    [0, 0.012, 1.2], // R
    [0.028, 0.01, -0.25], // S
    [0.3 * qt, 0.045 * qt, 0.3], // T
  ];
  const out: number[] = [];
  for (let i = 0; i < n; i++) {
    const t = i / sampleRateHz;
    let v = 0;
    for (const [c, w, amp] of waves) {
      // Periodic: also count the wave's copies one R-R before and after.
      for (const shift of [-rr, 0, rr]) v += amp * Math.exp(-((t - c - shift) ** 2) / (2 * w * w));
    }
    out.push(Math.round(v * 1000) / 1000);
  }
  return out;
}
