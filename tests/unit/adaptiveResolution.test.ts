/** The reduced-resolution controller: meets the target while moving, refines when still. */
import { describe, expect, it } from 'vitest';
import {
  createAdaptiveResolution,
  RESOLUTION_SCALES,
} from '../../app/renderer/gpu/adaptiveResolution.ts';

/** A renderer whose frame costs `fullMs` × scale² (+ a fixed overhead). */
const run = (fullMs: number, frames: number, targetMs = 33, overhead = 0) => {
  const a = createAdaptiveResolution({ targetMs });
  const scales: number[] = [];
  for (let i = 0; i < frames; i++) scales.push(a.moving(fullMs * a.scale ** 2 + overhead));
  return { a, scales };
};

describe('adaptive resolution', () => {
  it('a fast renderer stays at full resolution', () => {
    expect(run(12, 30).scales.every((s) => s === 1)).toBe(true);
  });
  it('a slow one drops to the largest scale that meets the target, and stays there', () => {
    const { a, scales } = run(200, 40); // 200 ms at full size: 0.35² · 200 = 24.5 ms ≤ 33
    expect(a.scale).toBe(0.35);
    expect(new Set(scales.slice(5)).size).toBe(1); // no flicker once settled
    expect(a.fullFrameMs).toBeCloseTo(200, 6);
    expect(a.still()).toBe(1);
  });
  it('steps up again when frames get cheaper, with a margin', () => {
    const a = createAdaptiveResolution({ targetMs: 33 });
    for (let i = 0; i < 20; i++) a.moving(200 * a.scale ** 2);
    expect(a.scale).toBe(0.35);
    for (let i = 0; i < 40; i++) a.moving(50 * a.scale ** 2);
    // 50 ms full: 0.75² · 50 = 28 ms ≤ 33 but > 0.85 · 33; 0.5² · 50 = 12.5 ms keeps the margin.
    expect(a.scale).toBe(0.5);
  });
  it('a cheap first frame does not hide the cost; the slowest renderer gets the smallest scale', () => {
    const a = createAdaptiveResolution({ targetMs: 33 });
    a.moving(15);
    for (let i = 0; i < 10; i++) a.moving(700 * a.scale ** 2);
    expect(a.scale).toBe(0.25);
    expect(a.moving(NaN)).toBe(0.25);
    expect(run(5000, 10).a.scale).toBe(RESOLUTION_SCALES.at(-1));
    const off = createAdaptiveResolution({ enabled: false });
    expect(off.moving(5000)).toBe(1);
  });
});
