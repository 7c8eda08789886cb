/**
 * Defect caliper: two clicks on the anatomy (the point where the ray's opacity reaches ½ — or,
 * in a translucent view, half of what the ray ends with —, found with the CPU twin of the ray
 * integral) give a 3D distance, and the catalogue size to use. The two points are joined by a
 * line on the view; Clear removes them; while measuring, the view says so (a crosshair, the
 * button "Measuring…") and Esc stops.
 */
import { suggestSize, type OccluderSize } from '../../shared/occluder/catalogue.ts';
import type { V3 } from '../../shared/math/vec3.ts';
import { el, section } from '../dom/dom.ts';

export interface Caliper {
  root: HTMLElement;
  readonly active: boolean;
  readonly points: readonly V3[];
  readonly diameterMm: number | null;
  /** Add a picked point (null: the click hit no surface). */
  add(p: V3 | null): void;
  /** Called whenever the points or the mode change (the slice views draw them too). */
  onChange(fn: () => void): () => void;
  /** Place the markers: project world points to CSS pixels inside the view. */
  layout(project: (p: V3) => [number, number] | null): void;
}

export function createCaliper(overlay: HTMLElement, useSize: (s: OccluderSize) => void): Caliper {
  let active = false;
  let points: V3[] = [];
  let suggestion: OccluderSize | null = null;
  const toggle = el('button', { type: 'button', 'aria-pressed': 'false' }, 'Measure defect');
  const result = el(
    'output',
    { 'aria-live': 'polite', 'aria-label': 'Defect diameter' },
    'Click “Measure defect”, then two points on the rim.',
  );
  const use = el('button', { type: 'button', disabled: '' }, 'Use suggested size');
  const clear = el('button', { type: 'button', disabled: '' }, 'Clear measurement');
  const markers = [0, 1].map(() => {
    const m = el('div', { class: 'caliper-marker', 'aria-hidden': 'true' });
    m.hidden = true;
    overlay.append(m);
    return m;
  });
  const NS = 'http://www.w3.org/2000/svg';
  const lineSvg = document.createElementNS(NS, 'svg');
  lineSvg.setAttribute('class', 'caliper-line');
  lineSvg.setAttribute('aria-hidden', 'true');
  const line = document.createElementNS(NS, 'line');
  lineSvg.append(line);
  lineSvg.style.display = 'none';
  overlay.append(lineSvg);
  const diameter = () =>
    points.length === 2
      ? Math.hypot(
          points[0]![0] - points[1]![0],
          points[0]![1] - points[1]![1],
          points[0]![2] - points[1]![2],
        )
      : null;
  const changed = new Set<() => void>();
  const show = () => {
    for (const fn of changed) fn();
    const d = diameter();
    suggestion = d === null ? null : suggestSize(d);
    if (d === null)
      result.textContent = active
        ? `Point ${points.length + 1} of 2: click the rim of the defect.`
        : 'Click “Measure defect”, then two points on the rim.';
    else
      result.textContent = `Defect diameter ${d.toFixed(1)} mm — suggested ${suggestion?.model ?? 'none (larger than the largest device)'}`;
    if (suggestion) use.removeAttribute('disabled');
    else use.setAttribute('disabled', '');
    toggle.setAttribute('aria-pressed', String(active));
    toggle.textContent = active ? 'Measuring… (Esc stops)' : 'Measure defect';
    if (active) overlay.dataset.measuring = '';
    else delete overlay.dataset.measuring;
    if (points.length) clear.removeAttribute('disabled');
    else clear.setAttribute('disabled', '');
  };
  const stop = (e: KeyboardEvent) => {
    if (e.key !== 'Escape' || !active) return;
    active = false;
    show();
  };
  document.addEventListener('keydown', stop);
  toggle.addEventListener('click', () => {
    active = !active;
    if (active) points = [];
    show();
  });
  clear.addEventListener('click', () => {
    points = [];
    active = false;
    show();
    for (const m of markers) m.hidden = true;
    lineSvg.style.display = 'none';
  });
  use.addEventListener('click', () => suggestion && useSize(suggestion));
  show();
  return {
    root: section('Defect caliper', toggle, result, use, clear),
    get active() {
      return active;
    },
    get points() {
      return points;
    },
    get diameterMm() {
      return diameter();
    },
    add(p) {
      if (!active) return;
      if (!p) {
        result.textContent = 'No surface under that point: try on the tissue.';
        return;
      }
      if (points.length === 2) points = [];
      points.push(p);
      if (points.length === 2) active = false;
      show();
    },
    onChange(fn) {
      changed.add(fn);
      return () => void changed.delete(fn);
    },
    layout(project) {
      const at = markers.map((m, i) => {
        const p = points[i];
        const s = p ? project(p) : null;
        m.hidden = !s;
        if (s) m.style.transform = `translate(${s[0] - 5}px, ${s[1] - 5}px)`;
        return s;
      });
      const [a, b] = at;
      lineSvg.style.display = a && b ? '' : 'none';
      if (a && b) {
        line.setAttribute('x1', String(a[0]));
        line.setAttribute('y1', String(a[1]));
        line.setAttribute('x2', String(b[0]));
        line.setAttribute('y2', String(b[1]));
      }
    },
  };
}
