/**
 * Reduced-resolution frames while the picture moves, full resolution when it is still. While the
 * user drags or the heart beats, the viewer times one frame in eight to completion (drawn, then
 * one pixel read back) and reports its cost; the cost per full-size frame is kept as
 * an average of time ÷ scale² (the work is the pixels), and the next frame takes the largest
 * scale whose predicted time meets the target. Going down is at once; going up needs the
 * prediction to stay under 85 % of the target, so the scale does not flicker. When the motion
 * stops the scale returns to 1 and one full frame refines the picture.
 *
 * Pure: no DOM or WebGL (the viewer applies the scale as its pixel ratio).
 */

/** Scales tried, largest first (fraction of the canvas's pixels per axis). */
export const RESOLUTION_SCALES = [1, 0.75, 0.5, 0.35, 0.25] as const;

/** The frame time interaction aims at, ms (30 frames a second). */
export const DEFAULT_TARGET_FRAME_MS = 33;

export interface AdaptiveResolution {
  readonly scale: number;
  /** ms per frame at full size, as measured (null before the first moving frame). */
  readonly fullFrameMs: number | null;
  readonly targetMs: number;
  /** A moving frame took `ms` at the current scale; returns the scale for the next one. */
  moving(ms: number): number;
  /** The motion stopped: back to full resolution. */
  still(): number;
}

export function createAdaptiveResolution(opts: { targetMs?: number; enabled?: boolean } = {}) {
  const targetMs = opts.targetMs ?? DEFAULT_TARGET_FRAME_MS;
  const enabled = opts.enabled ?? true;
  let scale = 1;
  let full: number | null = null;
  const predicted = (s: number) => full! * s * s;
  const r: AdaptiveResolution = {
    get scale() {
      return scale;
    },
    get fullFrameMs() {
      return full;
    },
    targetMs,
    moving(ms) {
      if (!enabled || !(ms > 0) || !Number.isFinite(ms)) return scale;
      const sample = ms / (scale * scale);
      full = full === null ? sample : 0.7 * full + 0.3 * sample;
      const fits =
        RESOLUTION_SCALES.find((s) => predicted(s) <= targetMs) ?? RESOLUTION_SCALES.at(-1)!;
      if (fits < scale) scale = fits;
      else if (fits > scale) {
        // The largest scale up that keeps a margin under the target (none: stay).
        const up = RESOLUTION_SCALES.find((s) => s > scale && predicted(s) <= 0.85 * targetMs);
        if (up !== undefined) scale = up;
      }
      return scale;
    },
    still() {
      scale = 1;
      return scale;
    },
  };
  return r;
}
