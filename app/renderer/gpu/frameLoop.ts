/** The viewer's frame loop (viewer.ts): on demand, and at a reduced resolution while moving. */
import type * as THREE from 'three';
import { createAdaptiveResolution } from './adaptiveResolution.ts';
import type { ViewerOptions } from './viewer.ts';

/**
 * The on-demand render loop: a change marks the frame dirty and one rAF draws it; while an
 * animator is set (playback) it runs before every frame. While the picture moves — an animator, a
 * drag — the pixel ratio follows adaptiveResolution.ts, and the first still frame is whole again.
 */
export function createFrameLoop(o: {
  renderer: THREE.WebGLRenderer;
  pixelRatio: number;
  opts: Pick<ViewerOptions, 'targetFrameMs' | 'adaptive'>;
  /** Draw one frame; its id. */
  draw(): number;
}) {
  const { renderer, pixelRatio } = o;
  let dirty = false;
  let animator: (() => void) | null = null;
  // Reduced resolution while moving (adaptiveResolution.ts): the scale is the pixel ratio's.
  const adaptive = createAdaptiveResolution({
    targetMs: o.opts.targetFrameMs,
    enabled: o.opts.adaptive,
  });
  let dragging = false;
  let movingFrames = 0;
  const onePixel = new Uint8Array(4);
  const applyScale = (s: number) => {
    if (renderer.getPixelRatio() !== pixelRatio * s) renderer.setPixelRatio(pixelRatio * s);
  };
  const moving = () => animator !== null || dragging;
  const motionStopped = () => {
    movingFrames = 0;
    if (adaptive.scale !== 1) {
      applyScale(adaptive.still());
      requestRender(); // refine: one full-resolution frame
    }
  };
  function renderNow(): number {
    dirty = false;
    return o.draw();
  }
  /**
   * A frame while moving. One in eight (from the second: the first may carry a compile) is timed
   * to completion — drawn, then one pixel read back, which waits for it — and its cost sets the
   * next frames' scale; the others are not held up, so the page's messages are not either.
   */
  function movingFrame() {
    if (movingFrames++ % 8 !== 1) return void renderNow();
    const t0 = performance.now();
    renderNow();
    const gl = renderer.getContext();
    gl.readPixels(0, 0, 1, 1, gl.RGBA, gl.UNSIGNED_BYTE, onePixel);
    applyScale(adaptive.moving(performance.now() - t0));
  }
  function tick() {
    if (animator) {
      animator();
      movingFrame();
      requestAnimationFrame(tick);
    } else if (dirty) {
      if (dragging) movingFrame();
      else renderNow();
    }
  }
  function requestRender() {
    if (dirty || animator) return;
    dirty = true;
    requestAnimationFrame(tick);
  }
  return {
    adaptive,
    renderNow,
    requestRender,
    setAnimator(fn: (() => void) | null) {
      const was = animator;
      animator = fn;
      if (fn && !was) requestAnimationFrame(tick);
      if (!fn && !moving()) motionStopped();
      if (!fn) requestRender();
    },
    /** A drag of the orbit controls started or ended. */
    setDragging(on: boolean) {
      dragging = on;
      if (!on && !moving()) motionStopped();
    },
    stop() {
      animator = null;
    },
  };
}
