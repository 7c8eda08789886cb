/**
 * This machine's wall clock at sub-millisecond resolution: performance.now() mapped onto the
 * system clock (Date.now()). performance.timeOrigin alone is not enough: Chromium derives it from
 * a coarse clock at navigation, and two processes on one machine were seen to disagree by
 * ~300 ms through it. The mapping is found at the instants Date.now() ticks (a busy wait of at
 * most a millisecond, a few times; the median is kept).
 */
export function calibratedWallClock(samples = 5): () => number {
  const offsets: number[] = [];
  for (let i = 0; i < samples; i++) {
    const start = Date.now();
    let p = performance.now();
    let d = Date.now();
    const give = p + 5;
    while (d === start && p < give) {
      p = performance.now();
      d = Date.now();
    }
    if (d !== start) offsets.push(d - p);
  }
  offsets.sort((a, b) => a - b);
  const offset = offsets.length ? offsets[offsets.length >> 1]! : performance.timeOrigin;
  return () => performance.now() + offset;
}
