/**
 * One slice pane's geometry and input (sliceViews.ts): the oblique pane's frame along the device
 * axis or the septal normal, each pane's plane through the crosshair, a pane's pointer, wheel
 * and key input turned into crosshair moves and scrolls, and the scale the window is shown on.
 */
import type { ObliqueMode, PaneId } from './sliceViews.ts';
import { addScaled, cross, dot, norm, scale, sub, type V3 } from '../../shared/math/vec3.ts';
import { quaternionToAxis } from '../../shared/occluder/pose.ts';
import type { AppContext } from '../context/appContext.ts';
import type { Caliper } from './caliper.ts';
import { axisToHu, huToAxis, type PrimaryImage } from '../../shared/schema/ctValues.ts';

/** a · (1/|a|): not vec3's a / |a|, which can differ in the last bit; the slices keep theirs. */
export const unit = (a: V3): V3 => scale(a, 1 / (norm(a) || 1));

export type ObliqueFrame = { center: V3; axis: V3; from: string };

/** The oblique slice's frame: the device's pose where it is shown, else the septum's. */
export function obliqueFrameOf(
  o: AppContext['projection']['shown']['occluder'],
  septum: { center: V3; normal: V3 } | null,
): ObliqueFrame | null {
  if (o.visible) {
    const axis = quaternionToAxis(o.rotation);
    const flip = septum && dot(axis, septum.normal) < 0 ? -1 : 1;
    return { center: [...o.position], axis: scale(axis, flip), from: 'Device axis' };
  }
  if (septum) return { center: septum.center, axis: septum.normal, from: 'Septal normal' };
  return null;
}

/** Where the slices are: the volume's bounds, the crosshair and the oblique's mode and offset. */
export interface SliceState {
  bounds: { center: V3 };
  halfExtent: number;
  crosshair: V3;
  oblique: ObliqueMode;
  obliqueOffset: number;
}

/**
 * A pane's plane at `width × height` CSS pixels: the axial, coronal and sagittal panes stay
 * centred on the volume at the crosshair's depth; the oblique one (`frame`, asked for only by
 * it: the septum is measured when first asked for) lies along or across its frame's axis.
 */
export function paneSlice(
  id: PaneId,
  width: number,
  height: number,
  s: SliceState,
  frame: () => ObliqueFrame | null,
) {
  const { bounds, halfExtent, crosshair } = s;
  const aspect = width / Math.max(1, height);
  let right: V3, up: V3, origin: V3;
  if (id === 'oblique') {
    const f = frame();
    if (!f) return null;
    const sup: V3 = [0, 0, 1];
    const perp = (v: V3, a: V3) => unit(sub(v, scale(a, dot(v, a))));
    if (s.oblique === 'along') {
      right = f.axis;
      up = Math.abs(dot(sup, f.axis)) > 0.95 ? perp([0, -1, 0], f.axis) : perp(sup, f.axis);
    } else {
      up = Math.abs(dot(sup, f.axis)) > 0.95 ? perp([0, -1, 0], f.axis) : perp(sup, f.axis);
      right = cross(scale(f.axis, -1), up); // seen from the left atrium, as the en face view
    }
    const normal = unit(cross(right, up));
    origin = addScaled(f.center, normal, s.obliqueOffset);
    return {
      origin,
      right: scale(right, halfExtent * aspect),
      up: scale(up, halfExtent),
      normal,
    };
  }
  const axes: Record<Exclude<PaneId, 'oblique'>, [V3, V3, V3]> = {
    // right, up, and the normal a scroll moves along (superior, posterior, left)
    axial: [
      [1, 0, 0],
      [0, -1, 0],
      [0, 0, 1],
    ],
    coronal: [
      [1, 0, 0],
      [0, 0, 1],
      [0, 1, 0],
    ],
    sagittal: [
      [0, 1, 0],
      [0, 0, 1],
      [1, 0, 0],
    ],
  };
  const [r0, u0, normal] = axes[id];
  [right, up] = [r0, u0];
  // The pane stays centred on the volume; only the slice's depth follows the crosshair.
  origin = addScaled(bounds.center, normal, dot(sub(crosshair, bounds.center), normal));
  return { origin, right: scale(right, halfExtent * aspect), up: scale(up, halfExtent), normal };
}

/** What a pane's pointer, wheel and keys act on. */
export interface PaneInputHost {
  look: { window: number; level: number };
  caliper: Caliper;
  worldAt(id: PaneId, x: number, y: number): V3 | null;
  setWindow(window: number, level: number): void;
  setCrosshair(p: V3): void;
  /** Step the pane's slice through the volume. */
  scroll(id: PaneId, steps: number): void;
}

/**
 * A pane's input: a click or a drag moves the crosshair (while the caliper measures, a click
 * places its point), a right-drag windows, the wheel and PageUp/Down (or the arrows) step.
 */
export function bindPaneInput(canvas: HTMLCanvasElement, id: PaneId, h: PaneInputHost): void {
  const { look, caliper } = h;
  let wl: { x: number; y: number; window: number; level: number } | null = null;
  let down: { x: number; y: number } | null = null;
  const local = (e: MouseEvent) => {
    const r = canvas.getBoundingClientRect();
    return [e.clientX - r.left, e.clientY - r.top] as const;
  };
  canvas.addEventListener('contextmenu', (e) => e.preventDefault());
  canvas.addEventListener('pointerdown', (e) => {
    canvas.setPointerCapture(e.pointerId);
    if (e.button === 2) wl = { x: e.clientX, y: e.clientY, window: look.window, level: look.level };
    else if (e.button === 0) down = { x: e.clientX, y: e.clientY };
  });
  canvas.addEventListener('pointermove', (e) => {
    if (wl) {
      h.setWindow(wl.window + (e.clientX - wl.x) / 300, wl.level - (e.clientY - wl.y) / 300);
      return;
    }
    if (down && !caliper.active && Math.hypot(e.clientX - down.x, e.clientY - down.y) > 4) {
      const p = h.worldAt(id, ...local(e));
      if (p) h.setCrosshair(p);
    }
  });
  canvas.addEventListener('pointerup', (e) => {
    const was = down;
    down = null;
    wl = null;
    if (!was || e.button !== 0) return;
    const p = h.worldAt(id, ...local(e));
    if (!p) return;
    if (caliper.active) caliper.add(p);
    else h.setCrosshair(p);
  });
  canvas.addEventListener(
    'wheel',
    (e) => {
      e.preventDefault();
      h.scroll(id, e.deltaY > 0 ? -1 : 1);
    },
    { passive: false },
  );
  canvas.addEventListener('keydown', (e) => {
    if (e.key === 'PageUp' || e.key === 'ArrowUp') h.scroll(id, 1);
    else if (e.key === 'PageDown' || e.key === 'ArrowDown') h.scroll(id, -1);
    else return;
    e.preventDefault();
    e.stopPropagation();
  });
}

/**
 * How the window and level are shown: on the 0–1 axis for an MR (its bytes have no unit), in
 * HU for a CT — a window's width `span` HU per unit of the axis, a level at `base` + span · l.
 */
export interface WindowScale {
  unit: '' | 'HU';
  span: number;
  base: number;
  /** The sliders' step, and how their bounds are rounded onto it (HU: whole units). */
  step: number;
  bound: (v: number) => number;
  initial: { window: number; level: number };
}
export function windowScale(image: PrimaryImage): WindowScale {
  if (image.scanner === 'MR')
    return {
      unit: '',
      span: 1,
      base: 0,
      step: 0.01,
      bound: (x) => x,
      initial: { window: 1, level: 0.5 },
    };
  const v = image.values;
  const span = axisToHu(1, v) - axisToHu(0, v);
  // A cardiac CTA window (W 800, L 200 HU): contrast blood bright, myocardium grey, fat dark.
  const initial = { window: 800 / span, level: huToAxis(200, v) };
  return { unit: 'HU', span, base: v.offset, step: 1, bound: Math.round, initial };
}

/**
 * The slice views' controls in the Views section: open, window and level, source, the oblique's
 * orientation. `setWindow` clamps and shows the window; `showOpen`, `showOblique` show state.
 */
