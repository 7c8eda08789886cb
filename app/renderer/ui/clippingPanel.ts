/**
 * The Clipping section: clip planes facing the view (through the orbit target) with an offset,
 * and the crop box in MR texture coordinates. Planes and box are document scope; the offset
 * slider is this window's handle on the last plane.
 */
import * as THREE from 'three';
import { CROP_COMPONENT, MAX_CLIP_PLANES, SESSION_FIELDS } from '../../shared/scene/fields.ts';
import { setClipPlanes, setCrop, type SceneState } from '../../shared/scene/sceneDoc.ts';
import type { AppContext, Panel } from '../appContext.ts';
import { assign, el, section } from './dom.ts';
import { fieldInput, fieldSlider } from './fieldControls.ts';

type Plane = SceneState['clipPlanes'][number];

export function createClippingPanel(ctx: AppContext): Panel {
  const { projection: pj, doc, me, viewer, commits } = ctx;
  const copyPlanes = (s: SceneState) => s.clipPlanes.map((q) => [...q] as Plane);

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

  const count = el('output', {}, '0 planes');
  const offsetField = SESSION_FIELDS.clipOffsetMm;
  const offset = fieldInput('range', 'session.clipOffsetMm', offsetField, offsetField.default);
  const planesWithOffset = (s: SceneState, v: number) => {
    const last = s.clipPlanes.at(-1);
    if (!last) return;
    const t = viewer.controls.target;
    last[3] = -(last[0] * t.x + last[1] * t.y + last[2] * t.z) + v;
  };
  const writePlanes = () => {
    setClipPlanes(doc, copyPlanes(pj.shown), me);
    pj.endPreview('clip');
  };
  offset.addEventListener('input', () => {
    const v = Number(offset.value);
    pj.preview('clip', (s) => planesWithOffset(s, v));
    commits.soon('clip', writePlanes);
  });
  offset.addEventListener('change', () => commits.now('clip', writePlanes));

  const add = el('button', { type: 'button' }, 'Add clip plane facing the view');
  add.addEventListener('click', () => {
    const planes = copyPlanes(pj.shown);
    if (planes.length >= MAX_CLIP_PLANES) return;
    // Keep the half-space away from the viewer, through the orbit target.
    const t = viewer.controls.target;
    const n = new THREE.Vector3().subVectors(t, viewer.camera.position).normalize();
    offset.value = String(offsetField.default);
    setClipPlanes(doc, [...planes, [n.x, n.y, n.z, -n.dot(t)]], me);
  });
  const clear = el('button', { type: 'button' }, 'Remove clip planes');
  clear.addEventListener('click', () => setClipPlanes(doc, [], me));

  const off = pj.on('change', () => {
    assign(count, 'textContent', `${pj.shown.clipPlanes.length} planes`);
    for (const c of crop) c.refresh();
  });
  return {
    root: section(
      'Clipping',
      add,
      clear,
      count,
      el('label', {}, 'Clip offset (mm)', offset),
      ...crop.map((c) => c.root),
    ),
    dispose: off,
  };
}
