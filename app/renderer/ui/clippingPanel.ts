/**
 * The Clipping section: clip planes and the crop box, both document scope. Each plane is a row —
 * select it, move it, remove it — and is drawn on the view as the outline where it cuts the MR
 * volume (the selected one bright). A plane's depth is its distance from the point the view
 * turns about (the orbit target) along the side it keeps, so + always cuts deeper, and the row says which way that is in the
 * patient ("toward the right atrium" when the plane is the septum's, else the body's axes).
 * The crop box is in MR texture coordinates.
 */
import * as THREE from 'three';
import type { V3 } from '../../shared/math/vec3.ts';
import { CROP_COMPONENT, MAX_CLIP_PLANES, SESSION_FIELDS } from '../../shared/schema/fields.ts';
import { setClipPlanes, setCrop, type SceneState } from '../../shared/scene/sceneDoc.ts';
import { planeBoxPolygon } from '../../shared/render/volumeGeometry.ts';
import type { Grid } from '../../shared/study/schema.ts';
import type { AppContext, Panel } from '../context/appContext.ts';
import { toViewport } from '../gpu/cameraView.ts';
import { assign, el, section } from '../dom/dom.ts';
import { fieldInput, fieldSlider } from './fieldControls.ts';

type Plane = SceneState['clipPlanes'][number];

/** The patient direction a unit vector points (LPS: +x left, +y posterior, +z superior). */
export function directionName(n: readonly number[], septum: V3 | null): string {
  if (septum) {
    const c = n[0]! * septum[0] + n[1]! * septum[1] + n[2]! * septum[2];
    if (c > 0.985) return 'toward the left atrium'; // within 10° of the septal normal
    if (c < -0.985) return 'toward the right atrium';
  }
  const names = [
    ['left', 'right'],
    ['posterior', 'anterior'],
    ['superior', 'inferior'],
  ] as const;
  const parts = [0, 1, 2]
    .map((a) => ({ a, v: n[a]! }))
    .filter((x) => Math.abs(x.v) >= 0.38) // more than ~22° toward that axis
    .sort((x, y) => Math.abs(y.v) - Math.abs(x.v))
    .map((x) => names[x.a]![x.v > 0 ? 0 : 1]);
  return `toward ${parts.join('-')}`;
}

export interface ClippingPanel extends Panel {
  /** The plane the depth slider moves (index into the scene's planes), or -1. */
  readonly selected: number;
  select(i: number): void;
  /** The septal normal (right → left) once measured: rows name the sign by the atria. */
  setSeptum(n: V3 | null): void;
}

export function createClippingPanel(
  ctx: AppContext,
  grid: Grid,
  overlay: HTMLElement,
): ClippingPanel {
  const { projection: pj, doc, me, viewer, commits } = ctx;
  const copyPlanes = (s: SceneState) => s.clipPlanes.map((q) => [...q] as Plane);
  let septum: V3 | null = null;
  let selected = -1;

  // A crop box with min > max on some axis is empty: the writer keeps min ≤ max.
  const writeCrop = () => {
    const c = pj.shown.crop;
    const min = c.min.map((v, i) => Math.min(v, c.max[i]!)) as SceneState['crop']['min'];
    setCrop(doc, { min, max: [...c.max] }, me);
    pj.endPreview('crop');
  };
  const crop = (['x', 'y', 'z'] as const).flatMap((axis, a) =>
    (['min', 'max'] as const).map((end) =>
      fieldSlider(ctx, {
        key: `crop.${axis}.${end}`,
        label: `Crop ${axis} ${end}`,
        path: 'clip.crop',
        field: CROP_COMPONENT,
        get: (s) => s.crop[end][a]!,
        preview: (s, v) => (s.crop[end][a] = v),
        commit: writeCrop,
      }),
    ),
  );

  /** Depth of a plane: its distance from the orbit target along the normal it keeps. */
  const depthOf = (p: readonly number[]) => {
    const t = viewer.controls.target;
    return -(p[3]! + p[0]! * t.x + p[1]! * t.y + p[2]! * t.z);
  };
  const withDepth = (p: Plane, depth: number) => {
    const t = viewer.controls.target;
    p[3] = -(depth + p[0] * t.x + p[1] * t.y + p[2] * t.z);
  };

  const count = el('output', {}, 'No clip planes');
  const list = el('ol', { class: 'clip-planes', 'aria-label': 'Clip planes' });
  const depthField = SESSION_FIELDS.clipOffsetMm;
  const writePlanes = () => {
    setClipPlanes(doc, copyPlanes(pj.shown), me);
    pj.endPreview('clip');
  };

  interface Row {
    li: HTMLLIElement;
    pick: HTMLButtonElement;
    depth: HTMLInputElement;
    label: HTMLSpanElement;
  }
  const rows: Row[] = [];
  const rowFor = (i: number): Row => {
    const pick = el('button', { type: 'button', 'aria-pressed': 'false' }, `Plane ${i + 1}`);
    pick.addEventListener('click', () => api.select(i));
    const depth = fieldInput('range', 'session.clipOffsetMm', depthField, 0);
    const label = el('span', {}, '');
    depth.addEventListener('input', () => {
      const v = Number(depth.value);
      api.select(i);
      pj.preview('clip', (s) => s.clipPlanes[i] && withDepth(s.clipPlanes[i]!, v));
      commits.soon('clip', writePlanes);
    });
    depth.addEventListener('change', () => commits.now('clip', writePlanes));
    const remove = el('button', { type: 'button' }, 'Remove');
    remove.setAttribute('aria-label', `Remove plane ${i + 1}`);
    remove.addEventListener('click', () => {
      const planes = copyPlanes(pj.shown);
      planes.splice(i, 1);
      if (selected >= planes.length) selected = planes.length - 1;
      setClipPlanes(doc, planes, me);
    });
    const li = el('li', {}, pick, el('label', {}, label, depth), remove);
    return { li, pick, depth, label };
  };

  const add = el('button', { type: 'button' }, 'Add clip plane facing the view');
  add.addEventListener('click', () => {
    const planes = copyPlanes(pj.shown);
    if (planes.length >= MAX_CLIP_PLANES) return;
    // Keep the half-space away from the viewer, through the orbit target.
    const t = viewer.controls.target;
    const n = new THREE.Vector3().subVectors(t, viewer.camera.position).normalize();
    selected = planes.length;
    setClipPlanes(doc, [...planes, [n.x, n.y, n.z, -n.dot(t)]], me);
  });
  const clear = el('button', { type: 'button' }, 'Remove clip planes');
  clear.addEventListener('click', () => setClipPlanes(doc, [], me));

  // The outlines: an SVG over the view, one polygon per plane where it cuts the MR volume.
  const NS = 'http://www.w3.org/2000/svg';
  const svg = document.createElementNS(NS, 'svg');
  svg.setAttribute('class', 'clip-outlines');
  svg.setAttribute('aria-hidden', 'true');
  overlay.append(svg);
  const drawOutlines = () => {
    const planes = pj.shown.clipPlanes;
    while (svg.childElementCount > planes.length) svg.lastElementChild!.remove();
    planes.forEach((p, i) => {
      let poly = svg.children[i] as SVGPolygonElement | undefined;
      if (!poly) {
        poly = document.createElementNS(NS, 'polygon');
        poly.addEventListener('click', () => api.select(i));
        svg.append(poly);
      }
      const pts = planeBoxPolygon(grid, p)
        .map((q) => toViewport(viewer, q))
        .filter((q): q is [number, number] => q !== null);
      poly.setAttribute('points', pts.map((q) => q.map((x) => x.toFixed(1)).join(',')).join(' '));
      poly.setAttribute('class', i === selected ? 'selected' : '');
      poly.dataset.plane = String(i);
    });
  };

  const refresh = () => {
    const planes = pj.shown.clipPlanes;
    if (selected >= planes.length) selected = planes.length - 1;
    if (selected < 0 && planes.length) selected = planes.length - 1;
    assign(
      count,
      'textContent',
      planes.length === 0
        ? 'No clip planes'
        : `${planes.length} plane${planes.length > 1 ? 's' : ''} · + cuts deeper`,
    );
    while (rows.length > planes.length) rows.pop()!.li.remove();
    while (rows.length < planes.length) {
      const r = rowFor(rows.length);
      rows.push(r);
      list.append(r.li);
    }
    planes.forEach((p, i) => {
      const r = rows[i]!;
      assign(
        r.label,
        'textContent',
        `Depth from the view’s centre (mm, + ${directionName(p, septum)})`,
      );
      r.depth.setAttribute(
        'aria-label',
        `Plane ${i + 1} depth (mm, + ${directionName(p, septum)})`,
      );
      if (!commits.pending('clip'))
        assign(r.depth, 'value', String(Math.round(depthOf(p) * 2) / 2));
      r.pick.setAttribute('aria-pressed', String(i === selected));
    });
    for (const c of crop) c.refresh();
    drawOutlines();
  };
  const offs = [pj.on('change', refresh), viewer.on('cameraChange', drawOutlines)];
  const resize = new ResizeObserver(drawOutlines);
  resize.observe(overlay);

  const api: ClippingPanel = {
    root: section('Clipping', add, clear, count, list, ...crop.map((c) => c.root)),
    get selected() {
      return selected;
    },
    select(i) {
      selected = i;
      refresh();
    },
    setSeptum(n) {
      septum = n;
      refresh();
    },
    dispose() {
      offs.forEach((f) => f());
      resize.disconnect();
      svg.remove();
    },
  };
  refresh();
  return api;
}
