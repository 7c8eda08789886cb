/** Compare a GPU image with the CPU reference; on failure keep both and a diff under test-results/. */
import { mkdirSync, writeFileSync } from 'node:fs';
import { encodePng } from './png.ts';

export interface ImageStats {
  meanError: number;
  p99Error: number;
  maxError: number;
  /** Pixels whose colour differs from the background by more than 8/255. */
  nonBackgroundFraction: number;
}

/** Per-pixel error = max over R, G, B of |gpu − cpu| in 8-bit units. */
export function compareImages(
  gpu: Uint8Array,
  cpu: Uint8Array,
  background: readonly number[] = [0, 0, 0],
): ImageStats {
  const n = gpu.length / 4;
  const errs = new Float64Array(n);
  let sum = 0,
    nonBg = 0;
  for (let i = 0; i < n; i++) {
    let e = 0,
      bg = 0;
    for (let c = 0; c < 3; c++) {
      e = Math.max(e, Math.abs(gpu[i * 4 + c]! - cpu[i * 4 + c]!));
      bg = Math.max(bg, Math.abs(gpu[i * 4 + c]! - Math.round(background[c]! * 255)));
    }
    errs[i] = e;
    sum += e;
    if (bg > 8) nonBg++;
  }
  errs.sort();
  return {
    meanError: sum / n,
    p99Error: errs[Math.floor(0.99 * (n - 1))]!,
    maxError: errs[n - 1]!,
    nonBackgroundFraction: nonBg / n,
  };
}

/** Rows from the bottom (GL) to rows from the top (PNG). */
function flip(px: Uint8Array, w: number, h: number): Uint8Array {
  const out = new Uint8Array(px.length);
  for (let y = 0; y < h; y++) out.set(px.subarray((h - 1 - y) * w * 4, (h - y) * w * 4), y * w * 4);
  return out;
}

export function saveComparison(
  name: string,
  w: number,
  h: number,
  gpu: Uint8Array,
  cpu: Uint8Array,
): string {
  const dir = `test-results/${name}`;
  mkdirSync(dir, { recursive: true });
  const diff = new Uint8Array(gpu.length);
  for (let i = 0; i < gpu.length; i += 4) {
    const e = Math.max(...[0, 1, 2].map((c) => Math.abs(gpu[i + c]! - cpu[i + c]!)));
    diff[i] = Math.min(255, e * 16);
    diff[i + 1] = diff[i + 2] = 0;
    diff[i + 3] = 255;
  }
  writeFileSync(`${dir}/gpu.png`, encodePng(w, h, flip(gpu, w, h)));
  writeFileSync(`${dir}/cpu.png`, encodePng(w, h, flip(cpu, w, h)));
  writeFileSync(`${dir}/diff.png`, encodePng(w, h, flip(diff, w, h)));
  return dir;
}
