/**
 * Slice views beside the 3D view, the layout 3D Slicer, OHIF and NiiVue users expect: axial,
 * coronal and sagittal slices through one crosshair point, and an oblique slice through the
 * device (or, with no device placed, the septum) — along its axis, or across it (en face). Each
 * shows the phase on screen and follows the beat from the resident textures (sliceRenderer.ts:
 * nothing uploaded), windowed (sliders, or a right-drag on a slice), with the masks shown in 3D
 * drawn as outlines and the device's cross-section from the CPU twin of its SDF.
 *
 * A click (or a drag) on a slice moves the crosshair, so the other slices follow; a click on the
 * 3D view moves it to the anatomy under the pointer (`setCrosshair`). The wheel or PageUp/Down
 * steps a slice through the volume. While the caliper measures, clicks on a slice place its
 * points there — in a slice the defect's edge is unambiguous. Layout, crosshair and window are
 * this window's (session scope), like the camera. A CT's window and level are set and shown in
 * HU (through the study's byte scale; it opens on a cardiac window), an MR's on its 0–1 axis.
 */
import { addScaled, dot, type V3 } from '../../shared/math/vec3.ts';
import { gridBounds } from '../../shared/render/volumeGeometry.ts';
import type { Grid } from '../../shared/study/schema.ts';
import { channelName, MASK_CHANNELS, type ChannelId } from '../../shared/schema/channels.ts';
import type { AppContext, Panel } from '../context/appContext.ts';
import { createSliceRenderer, type SlicePlane, type SliceLook } from '../gpu/sliceRenderer.ts';
import type { Caliper } from './caliper.ts';
import { createDeviceSection, drawCaliper, drawCrosshair, drawLetters } from './sliceOverlays.ts';
import { assign, el, range, select } from '../dom/dom.ts';
import {
  bindPaneInput,
  obliqueFrameOf,
  paneSlice,
  windowScale,
  type WindowScale,
} from './slicePanes.ts';

export type PaneId = 'axial' | 'coronal' | 'sagittal' | 'oblique';
export type ObliqueMode = 'along' | 'across';

export interface SliceViews extends Panel {
  /** The controls, for the Views section. */
  readonly controls: HTMLElement;
  readonly open: boolean;
  setOpen(open: boolean): void;
  readonly crosshair: V3;
  setCrosshair(p: V3): void;
  /** A pane's plane and size in CSS pixels (tests and the probe). */
  plane(id: PaneId): (SlicePlane & { width: number; height: number; normal: V3 }) | null;
  /** The world point under a pane's CSS pixel. */
  worldAt(id: PaneId, x: number, y: number): V3 | null;
  readonly look: SliceLook;
  setOblique(mode: ObliqueMode): void;
  /** Frames drawn (tests wait on it). */
  readonly drawn: number;
  /** A pane's slice as the GPU draws it, before the canvas overlays (tests hold it to the CPU). */
  image(
    id: PaneId,
    masks: boolean,
  ): { rgba: Uint8ClampedArray; width: number; height: number } | null;
}

/** Slicer's colours: red axial, green coronal, yellow sagittal; the oblique is blue. */
const PANES: { id: PaneId; name: string; colour: string }[] = [
  { id: 'axial', name: 'Axial', colour: '#e05252' },
  { id: 'coronal', name: 'Coronal', colour: '#5bbf5b' },
  { id: 'sagittal', name: 'Sagittal', colour: '#e0c040' },
  { id: 'oblique', name: 'Device axis', colour: '#6fb7ff' },
];

export function createSliceViews(
  ctx: AppContext,
  main: HTMLElement,
  grid: Grid,
  caliper: Caliper,
  /** The septum (centre, right → left normal) as last measured: the oblique slice's fallback. */
  septumOf: () => { center: V3; normal: V3 } | null,
): SliceViews {
  const { viewer, projection: pj } = ctx;
  const bounds = gridBounds(grid);
  const halfExtent = bounds.radius * 0.62;
  const step = Math.min(...grid.spacing);
  let open = false;
  let crosshair: V3 = [...bounds.center];
  let oblique: ObliqueMode = 'along';
  let obliqueOffset = 0;
  let drawn = 0;
  const scale = windowScale(ctx.timing.image);
  const look: { window: number; level: number; source: 'mr' | 'us'; masks: ChannelId[] } = {
    ...scale.initial,
    source: 'mr',
    masks: [],
  };
  const gl = createSliceRenderer(viewer, ctx.timing.mrLayout);

  const root = el('div', { id: 'slices', 'aria-label': 'Slice views' });
  root.hidden = true;
  main.insertBefore(root, main.querySelector('#panel'));
  const panes = PANES.map((p) => {
    const canvas = el('canvas', {
      tabindex: '0',
      'aria-label': `${p.name} slice`,
      'data-pane': p.id,
    });
    const caption = el('div', { class: 'slice-caption' }, p.name);
    const box = el('div', { class: 'slice-pane' }, canvas, caption);
    box.style.borderColor = p.colour;
    root.append(box);
    return { ...p, canvas, caption, box, device: createDeviceSection() };
  });

  const obliqueFrame = () => obliqueFrameOf(pj.shown.occluder, septumOf());

  const planeOf = (id: PaneId, width: number, height: number) =>
    paneSlice(
      id,
      width,
      height,
      { bounds, halfExtent, crosshair, oblique, obliqueOffset },
      obliqueFrame,
    );

  const sizeOf = (c: HTMLCanvasElement) => ({
    width: Math.max(8, Math.round(c.clientWidth)),
    height: Math.max(8, Math.round(c.clientHeight)),
  });

  const worldAt = (id: PaneId, x: number, y: number): V3 | null => {
    const pane = panes.find((p) => p.id === id)!;
    const { width, height } = sizeOf(pane.canvas);
    const pl = planeOf(id, width, height);
    if (!pl) return null;
    const sx = (x / width) * 2 - 1,
      sy = 1 - (y / height) * 2;
    return addScaled(addScaled(pl.origin, pl.right, sx), pl.up, sy);
  };
  const drawPane = (pane: (typeof panes)[number]) => {
    const { width, height } = sizeOf(pane.canvas);
    if (pane.canvas.width !== width) pane.canvas.width = width;
    if (pane.canvas.height !== height) pane.canvas.height = height;
    const g = pane.canvas.getContext('2d')!;
    const pl = planeOf(pane.id, width, height);
    if (!pl || !viewer.material.uniforms.uMrGrid0!.value) {
      g.fillStyle = '#0f1114';
      g.fillRect(0, 0, width, height);
      g.fillStyle = '#9ab';
      g.font = '12px system-ui';
      g.fillText(pl ? 'Loading…' : 'No device placed and no septum measured', 8, height / 2);
      pane.caption.textContent = pane.name;
      return;
    }
    g.putImageData(new ImageData(gl.render(pl, look, width, height), width, height), 0, 0);
    pane.device(
      g,
      pj.shown.occluder.visible ? pj.params.uniforms.occluder : null,
      pl,
      width,
      height,
    );
    drawCrosshair(g, pl, width, height, crosshair, Math.max(2, step));
    drawCaliper(g, pl, width, height, caliper.points, caliper.diameterMm);
    drawLetters(g, pl, width, height);
    const depth = dot(crosshair, pl.normal);
    pane.caption.textContent =
      pane.id === 'oblique'
        ? `${obliqueFrame()!.from} · ${oblique === 'along' ? 'along' : 'across (en face)'}${obliqueOffset ? ` · ${obliqueOffset > 0 ? '+' : ''}${obliqueOffset.toFixed(1)} mm` : ''}`
        : `${pane.name} · ${['x', 'y', 'z'][[0, 1, 2].find((a) => Math.abs(pl.normal[a]!) > 0.5)!]} = ${depth.toFixed(1)} mm`;
  };

  let scheduled = false;
  const schedule = () => {
    if (!open || scheduled) return;
    scheduled = true;
    requestAnimationFrame(() => {
      scheduled = false;
      if (!open) return;
      look.masks = MASK_CHANNELS.filter((c) => pj.shown.channels[c.id]?.visible).map(
        (c) => c.id as ChannelId,
      );
      for (const p of panes) drawPane(p);
      drawn++;
    });
  };

  // Input on the panes: a step of the wheel or a key moves a slice by the finest spacing.
  const scroll = (id: PaneId, steps: number) => {
    const pl = planeOf(id, 100, 100);
    if (!pl) return;
    if (id === 'oblique') obliqueOffset += steps * step;
    else api.setCrosshair(addScaled(crosshair, pl.normal, steps * step));
    schedule();
  };
  for (const pane of panes)
    bindPaneInput(pane.canvas, pane.id, {
      look,
      caliper,
      worldAt,
      setWindow: (w, l) => ui.setWindow(w, l),
      setCrosshair: (p) => api.setCrosshair(p),
      scroll,
    });

  const ui = createSliceControls(look, scale, channelName('mr', ctx.timing.image.scanner), {
    toggle: () => api.setOpen(!open),
    oblique: (mode) => api.setOblique(mode),
    changed: schedule,
  });

  const offs = [pj.on('frame', schedule), pj.on('change', schedule), caliper.onChange(schedule)];
  const resize = new ResizeObserver(schedule);
  resize.observe(root);

  const api: SliceViews = {
    root,
    controls: ui.controls,
    get open() {
      return open;
    },
    setOpen(v) {
      open = v;
      root.hidden = !v;
      ui.showOpen(v);
      schedule();
    },
    get crosshair() {
      return crosshair;
    },
    setCrosshair(p) {
      crosshair = [...p];
      schedule();
    },
    plane(id) {
      const pane = panes.find((p) => p.id === id)!;
      const size = sizeOf(pane.canvas);
      const pl = planeOf(id, size.width, size.height);
      return pl && { ...pl, ...size };
    },
    worldAt,
    get look() {
      return look as SliceLook;
    },
    setOblique(mode) {
      oblique = mode;
      obliqueOffset = 0;
      ui.showOblique(mode);
      schedule();
    },
    get drawn() {
      return drawn;
    },
    image(id, masks) {
      const pane = panes.find((p) => p.id === id)!;
      const { width, height } = sizeOf(pane.canvas);
      const pl = planeOf(id, width, height);
      if (!pl || !viewer.material.uniforms.uMrGrid0!.value) return null;
      const rgba = gl.render(pl, { ...look, masks: masks ? look.masks : [] }, width, height);
      return { rgba, width, height };
    },
    dispose() {
      offs.forEach((f) => f());
      resize.disconnect();
      gl.dispose();
      root.remove();
    },
  };
  return api;
}

function createSliceControls(
  look: { window: number; level: number; source: 'mr' | 'us' },
  scale: WindowScale,
  primary: string,
  on: { toggle(): void; oblique(mode: ObliqueMode): void; changed(): void },
) {
  const toggle = el('button', { type: 'button', 'aria-pressed': 'false' }, 'Show slice views');
  toggle.addEventListener('click', () => on.toggle());
  const { span, base, unit, bound } = scale;
  const shownWindow = (w: number) => w * span,
    shownLevel = (l: number) => base + l * span;
  const label = (what: string) => (unit ? `${what} (${unit})` : what);
  const win = range(
    label('Slice window'),
    bound(shownWindow(0.02)),
    bound(shownWindow(1)),
    scale.step,
    shownWindow(look.window),
    (v) => setWindow(v / span, look.level),
  );
  const lev = range(
    label('Slice level'),
    bound(shownLevel(0)),
    bound(shownLevel(1)),
    scale.step,
    shownLevel(look.level),
    (v) => setWindow(look.window, (v - base) / span),
  );
  // A CT's window in words (a slider shows no number); an MR's axis has no unit to say.
  const readout = el('output', { id: 'slice-window-readout', 'aria-live': 'polite' }, '');
  const showReadout = () => {
    const w = Math.round(shownWindow(look.window)),
      l = Math.round(shownLevel(look.level));
    if (unit) assign(readout, 'textContent', `W ${w} · L ${l} ${unit}`);
  };
  showReadout();
  const source = select('Slice source', [primary, 'Ultrasound'], primary, (v) => {
    look.source = v === 'Ultrasound' ? 'us' : 'mr';
    on.changed();
  });
  const obl = select(
    'Oblique slice',
    ['along the axis', 'across the axis (en face)'],
    'along the axis',
    (v) => on.oblique(v.startsWith('along') ? 'along' : 'across'),
  );
  const settings = el(
    'div',
    { class: 'slice-settings' },
    win.root,
    lev.root,
    ...(unit ? [readout] : []),
    source.root,
    obl.root,
  );
  settings.hidden = true;
  const controls = el('div', {}, toggle, settings);
  function setWindow(w: number, l: number) {
    look.window = Math.min(1, Math.max(0.02, w));
    look.level = Math.min(1, Math.max(0, l));
    win.input.value = String(shownWindow(look.window));
    lev.input.value = String(shownLevel(look.level));
    showReadout();
    on.changed();
  }
  return {
    controls,
    setWindow,
    showOpen(v: boolean) {
      settings.hidden = !v;
      toggle.setAttribute('aria-pressed', String(v));
      toggle.textContent = v ? 'Hide slice views' : 'Show slice views';
    },
    showOblique(mode: ObliqueMode) {
      obl.input.value = mode === 'along' ? 'along the axis' : 'across the axis (en face)';
    },
  };
}
