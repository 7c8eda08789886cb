/**
 * Lookup-table editor: the channel's histogram (log counts) behind its opacity curve, with
 * draggable control points. Each point is a focusable slider (arrow keys move it, and only it;
 * Delete removes it); a double click adds one. Colours between points are interpolated from the
 * existing ones. Handles persist while points move, so a drag keeps its pointer capture and the
 * keyboard its focus; the document's echo of a drag in progress is not applied back onto it.
 */
import type { LutPoint } from '../../shared/schema/lutPresets.ts';

export interface LutEditor {
  root: HTMLElement;
  setPoints(points: readonly LutPoint[]): void;
  setHistogram(counts: ArrayLike<number> | null): void;
}

const W = 220,
  H = 80,
  /** Room around the plot for the handles (radius 4.5 and their stroke). */
  PAD = 6;
const SVG = 'http://www.w3.org/2000/svg';

/** `final`: the edit is done (released, a key, a new or removed point); else a drag moves on. */
export function createLutEditor(
  name: string,
  onChange: (points: LutPoint[], final: boolean) => void,
): LutEditor {
  const root = document.createElement('div');
  root.className = 'lut-editor';
  const svg = document.createElementNS(SVG, 'svg');
  // A margin around the plot, so the end points' handles are whole and grabbable.
  svg.setAttribute('viewBox', `${-PAD} ${-PAD} ${W + 2 * PAD} ${H + 2 * PAD}`);
  svg.setAttribute('width', String(W + 2 * PAD));
  svg.setAttribute('height', String(H + 2 * PAD));
  svg.setAttribute('role', 'group');
  svg.setAttribute('aria-label', `${name} opacity curve`);
  root.append(svg);
  const hist = document.createElementNS(SVG, 'path');
  hist.setAttribute('fill', '#2a3340');
  const curve = document.createElementNS(SVG, 'polyline');
  curve.setAttribute('fill', 'none');
  curve.setAttribute('stroke', '#e6e6e6');
  curve.setAttribute('stroke-width', '1.5');
  svg.append(hist, curve);
  let points: LutPoint[] = [];
  /** One handle per point, kept while the points are the same in number (focus and pointer
   * capture stay on them while they move). */
  let handles: SVGCircleElement[] = [];
  /** A drag in progress: the document's echo of earlier moves must not pull the point back. */
  let dragging = false;
  // Opacity axis: the top of the editor is alpha = 0.5 (tables are per-voxel opacities; most
  // useful values are small), clamped to [0, 1] on edit.
  const A_MAX = 0.5;
  const toX = (x: number) => x * W;
  const toY = (a: number) => H - (Math.min(a, A_MAX) / A_MAX) * (H - 4) - 2;
  const fromEvent = (e: PointerEvent | MouseEvent) => {
    const r = svg.getBoundingClientRect();
    const u = ((e.clientX - r.left) / r.width) * (W + 2 * PAD) - PAD;
    const v = ((e.clientY - r.top) / r.height) * (H + 2 * PAD) - PAD;
    return {
      x: Math.min(1, Math.max(0, u / W)),
      a: Math.min(A_MAX, Math.max(0, ((H - 2 - v) / (H - 4)) * A_MAX)),
    };
  };
  const emit = (final = true) =>
    onChange(
      points.map((p) => ({ ...p })),
      final,
    );

  function colourAt(x: number): Pick<LutPoint, 'r' | 'g' | 'b'> {
    const s = [...points].sort((p, q) => p.x - q.x);
    let k = 0;
    while (k < s.length - 1 && s[k + 1]!.x < x) k++;
    const p = s[k]!,
      n = s[Math.min(k + 1, s.length - 1)]!;
    const f = n.x === p.x ? 0 : Math.min(1, Math.max(0, (x - p.x) / (n.x - p.x)));
    return { r: p.r + (n.r - p.r) * f, g: p.g + (n.g - p.g) * f, b: p.b + (n.b - p.b) * f };
  }

  function handle(i: number): SVGCircleElement {
    const c = document.createElementNS(SVG, 'circle');
    c.setAttribute('r', '4.5');
    c.setAttribute('stroke', '#fff');
    c.setAttribute('tabindex', '0');
    c.setAttribute('role', 'slider');
    c.setAttribute('aria-valuemin', '0');
    c.setAttribute('aria-valuemax', '1');
    c.addEventListener('pointerdown', (e) => {
      e.preventDefault();
      c.focus();
      c.setPointerCapture(e.pointerId);
      dragging = true;
      const move = (ev: PointerEvent) => {
        const q = fromEvent(ev);
        points[i] = { ...points[i]!, x: q.x, a: q.a };
        render();
        emit(false);
      };
      const up = () => {
        dragging = false;
        c.removeEventListener('pointermove', move);
        c.removeEventListener('pointerup', up);
        c.removeEventListener('pointercancel', up);
        emit(); // the document ends on where the point was let go
      };
      c.addEventListener('pointermove', move);
      c.addEventListener('pointerup', up);
      c.addEventListener('pointercancel', up);
    });
    c.addEventListener('keydown', (e) => {
      const p0 = points[i]!;
      const step = e.shiftKey ? 0.05 : 0.01;
      let next: LutPoint | null = null;
      if (e.key === 'ArrowUp') next = { ...p0, a: Math.min(1, p0.a + step * A_MAX) };
      else if (e.key === 'ArrowDown') next = { ...p0, a: Math.max(0, p0.a - step * A_MAX) };
      else if (e.key === 'ArrowRight') next = { ...p0, x: Math.min(1, p0.x + step) };
      else if (e.key === 'ArrowLeft') next = { ...p0, x: Math.max(0, p0.x - step) };
      else if ((e.key === 'Delete' || e.key === 'Backspace') && points.length > 1) {
        points.splice(i, 1);
        render();
        emit();
        e.preventDefault();
        return;
      }
      if (!next) return;
      // The arrows move this point, never the phase or anything else on the page.
      e.preventDefault();
      e.stopPropagation();
      points[i] = next;
      render();
      emit();
    });
    return c;
  }

  function render() {
    if (handles.length !== points.length) {
      const focused = handles.indexOf(document.activeElement as SVGCircleElement);
      for (const c of handles) c.remove();
      handles = points.map((_, i) => handle(i));
      svg.append(...handles);
      handles[Math.min(focused, handles.length - 1)]?.focus();
    }
    const order = points.map((p, i) => ({ p, i })).sort((u, v) => u.p.x - v.p.x);
    curve.setAttribute('points', order.map(({ p }) => `${toX(p.x)},${toY(p.a)}`).join(' '));
    order.forEach(({ p, i }, rank) => {
      const c = handles[i]!;
      c.setAttribute('cx', String(toX(p.x)));
      c.setAttribute('cy', String(toY(p.a)));
      c.setAttribute('fill', `rgb(${p.r * 255},${p.g * 255},${p.b * 255})`);
      c.setAttribute('aria-label', `${name} opacity point ${rank + 1}`);
      c.setAttribute('aria-valuenow', p.a.toFixed(3));
      c.setAttribute('aria-valuetext', `value ${Math.round(p.x * 255)}, opacity ${p.a.toFixed(3)}`);
    });
  }
  svg.addEventListener('dblclick', (e) => {
    const q = fromEvent(e);
    points.push({ x: q.x, a: q.a, ...colourAt(q.x) });
    render();
    emit();
  });

  return {
    root,
    setPoints(p) {
      if (dragging) return; // the drag's own writes coming back, older than the pointer
      points = p.map((q) => ({ ...q }));
      render();
    },
    setHistogram(counts) {
      if (!counts) return hist.setAttribute('d', '');
      let max = 0;
      for (let i = 1; i < counts.length; i++) max = Math.max(max, Math.log1p(counts[i]!)); // bin 0 (empty space) would dwarf the rest
      const d = [`M0,${H}`];
      for (let i = 0; i < counts.length; i++)
        d.push(
          `L${(i / (counts.length - 1)) * W},${H - (max ? Math.min(1, Math.log1p(counts[i]!) / max) : 0) * (H - 2)}`,
        );
      d.push(`L${W},${H}Z`);
      hist.setAttribute('d', d.join(' '));
    },
  };
}
