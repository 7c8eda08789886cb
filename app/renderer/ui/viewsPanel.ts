/**
 * The Views section: one click to the views that show the defect — left-atrial and right-atrial
 * en face (the septum square on, the near atrium cut away), four-chamber, short axis — computed
 * from the study at the phase on screen (the septal plane where the atrial masks meet, or the
 * device's axis and centre where a device is placed; the LV long axis from the myocardium), and
 * the front view. The camera is this window's, published to presence like any camera move (a
 * follower sees it); the clip plane that opens the view is written to the document, one undo
 * step.
 */
import * as THREE from 'three';
import {
  measureAnatomy,
  standardView,
  STANDARD_VIEWS,
  type Anatomy,
  type Plane,
  type SeptalFrame,
  type StandardViewId,
} from '../../shared/render/anatomyAxes.ts';
import type { V3 } from '../../shared/math/vec3.ts';
import { asFullMrGrid } from '../../shared/schema/channels.ts';
import { quaternionToAxis } from '../../shared/occluder/pose.ts';
import { setClipPlanes } from '../../shared/scene/sceneDoc.ts';
import { gridBounds } from '../../shared/render/volumeGeometry.ts';
import type { AppContext, Panel } from '../context/appContext.ts';
import { setCameraOf } from '../gpu/cameraView.ts';
import type { Residency } from '../gpu/residency.ts';
import { el, section } from '../dom/dom.ts';

export interface ViewsPanel extends Panel {
  setResidency(r: Residency): void;
  /** Measure (once per phase) and go to a view; resolves to the panel's line. */
  go(id: StandardViewId | 'front'): string;
  /** The anatomy at the phase on screen (null before the phase is resident). */
  anatomy(): Anatomy | null;
  /** The septum as last measured (measured at the phase on screen if never yet). */
  septum(): Plane | null;
  onSeptum(fn: (s: Plane | null) => void): void;
}

export function createViewsPanel(ctx: AppContext, extra: HTMLElement[] = []): ViewsPanel {
  const { projection: pj, viewer, doc, me } = ctx;
  let residency: Residency | null = null;
  const measured = new Map<number, Anatomy>();
  const septumListeners = new Set<(s: Plane | null) => void>();
  let lastSeptum: Plane | null | undefined;
  const line = el('output', { 'aria-live': 'polite', 'aria-label': 'View' }, '');

  const phaseOnScreen = () => {
    const f = pj.frame.mr;
    return f.frac < 0.5 ? f.k0 : f.k1;
  };
  const anatomy = (): Anatomy | null => {
    if (!residency) return null;
    const k = phaseOnScreen();
    const data = residency.mrData[k];
    if (!data) return null;
    let a = measured.get(k);
    if (!a) {
      a = measureAnatomy(asFullMrGrid(data, residency.mrLayout), residency.mrGrid);
      measured.set(k, a);
      lastSeptum = a.septum;
      for (const fn of septumListeners) fn(a.septum);
    }
    return a;
  };

  const go = (id: StandardViewId | 'front'): string => {
    viewer.controls.dispatchEvent({ type: 'start' }); // a view chosen here stops following
    try {
      if (id === 'front') {
        viewer.resetView();
        setClipPlanes(doc, [], me);
        return 'Front view (anterior, head up)';
      }
      const a = anatomy();
      if (!a) return 'The phase on screen is still loading.';
      const o = pj.shown.occluder;
      const septum: SeptalFrame | null = o.visible
        ? {
            normal: orient(quaternionToAxis(o.rotation), a.septum?.normal ?? null),
            center: [...o.position],
            from: 'device',
          }
        : a.septum && { normal: a.septum.normal, center: a.septum.center, from: 'masks' };
      // Half the front view's distance: the heart, not the whole field of view, fills the view.
      const halfFov = THREE.MathUtils.degToRad(viewer.camera.fov / 2);
      const distance = (0.45 * gridBounds(residency!.mrGrid).radius) / Math.sin(halfFov);
      const v = standardView(id, septum, a.lv, { distance });
      const name = STANDARD_VIEWS.find((s) => s.id === id)!.name;
      if (typeof v === 'string') return `${name}: ${v}`;
      setCameraOf(viewer, { ...v.camera, fov: viewer.camera.fov });
      setClipPlanes(doc, v.clipPlanes, me);
      return `${name}, from ${v.from} at phase ${phaseOnScreen() + 1}`;
    } finally {
      viewer.controls.dispatchEvent({ type: 'end' });
    }
  };

  const buttons = [...STANDARD_VIEWS, { id: 'front' as const, name: 'Front', needs: '' }].map(
    (v) => {
      const b = el('button', { type: 'button', 'data-view': v.id }, v.name);
      b.addEventListener('click', () => (line.textContent = go(v.id)));
      return b;
    },
  );
  return {
    root: section('Views', el('div', { class: 'standard-views' }, ...buttons), line, ...extra),
    setResidency(r) {
      residency = r;
    },
    go(id) {
      const text = go(id);
      line.textContent = text;
      return text;
    },
    anatomy,
    septum() {
      if (lastSeptum === undefined) anatomy();
      return lastSeptum ?? null;
    },
    onSeptum(fn) {
      septumListeners.add(fn);
    },
    dispose() {
      septumListeners.clear();
    },
  };
}

/** The device axis turned to point right → left like the septal normal, where that is known. */
function orient(axis: V3, septal: V3 | null): V3 {
  if (!septal) return axis;
  const d = axis[0] * septal[0] + axis[1] * septal[1] + axis[2] * septal[2];
  return d < 0 ? [-axis[0], -axis[1], -axis[2]] : axis;
}
