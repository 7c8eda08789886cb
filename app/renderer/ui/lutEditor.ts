/**
 * Lookup-table editor: the channel's histogram (log counts) behind its opacity curve, with
 * draggable control points. Each point is a focusable slider (arrow keys move it, Delete removes
 * it); a double click adds one. Colours between points are interpolated from the existing ones.
 */
import type { LutPoint } from '../../shared/render/lut.ts';

export interface LutEditor {
  root: HTMLElement;
  setPoints(points: readonly LutPoint[]): void;
  setHistogram(counts: ArrayLike<number> | null): void;
}

const W = 220,
  H = 80;
const SVG = 'http://www.w3.org/2000/svg';

export function createLutEditor(name: string, onChange: (points: LutPoint[]) => void): LutEditor {
  const root = document.createElement('div');
  root.className = 'lut-editor';
  const svg = document.createElementNS(SVG, 'svg');
  svg.setAttribute('viewBox', `0 0 ${W} ${H}`);
  svg.setAttribute('width', String(W));
  svg.setAttribute('height', String(H));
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
  // Opacity axis: the top of the editor is alpha = 0.5 (tables are per-voxel opacities; most
  // useful values are small), clamped to [0, 1] on edit.
  const A_MAX = 0.5;
  const toX = (x: number) => x * W;
  const toY = (a: number) => H - (Math.min(a, A_MAX) / A_MAX) * (H - 4) - 2;
  const fromEvent = (e: PointerEvent | MouseEvent) => {
    const r = svg.getBoundingClientRect();
    return {
      x: Math.min(1, Math.max(0, (e.clientX - r.left) / r.width)),
      a: Math.min(
        A_MAX,
        Math.max(0, ((H - 2 - (e.clientY - r.top) * (H / r.height)) / (H - 4)) * A_MAX),
      ),
    };
  };
  const emit = () => onChange(points.map((p) => ({ ...p })));

  function colourAt(x: number): Pick<LutPoint, 'r' | 'g' | 'b'> {
    const s = [...points].sort((p, q) => p.x - q.x);
    let k = 0;
    while (k < s.length - 1 && s[k + 1]!.x < x) k++;
    const p = s[k]!,
      n = s[Math.min(k + 1, s.length - 1)]!;
    const f = n.x === p.x ? 0 : Math.min(1, Math.max(0, (x - p.x) / (n.x - p.x)));
    return { r: p.r + (n.r - p.r) * f, g: p.g + (n.g - p.g) * f, b: p.b + (n.b - p.b) * f };
  }

  function render() {
    for (const c of [...svg.querySelectorAll('circle')]) c.remove();
    const sorted = points.map((p, i) => ({ p, i })).sort((u, v) => u.p.x - v.p.x);
    curve.setAttribute('points', sorted.map(({ p }) => `${toX(p.x)},${toY(p.a)}`).join(' '));
    sorted.forEach(({ p, i }, rank) => {
      const c = document.createElementNS(SVG, 'circle');
      c.setAttribute('cx', String(toX(p.x)));
      c.setAttribute('cy', String(toY(p.a)));
      c.setAttribute('r', '4.5');
      c.setAttribute('fill', `rgb(${p.r * 255},${p.g * 255},${p.b * 255})`);
      c.setAttribute('stroke', '#fff');
      c.setAttribute('tabindex', '0');
      c.setAttribute('role', 'slider');
      c.setAttribute('aria-label', `${name} opacity point ${rank + 1}`);
      c.setAttribute('aria-valuemin', '0');
      c.setAttribute('aria-valuemax', '1');
      c.setAttribute('aria-valuenow', p.a.toFixed(3));
      c.setAttribute('aria-valuetext', `value ${Math.round(p.x * 255)}, opacity ${p.a.toFixed(3)}`);
      c.addEventListener('pointerdown', (e) => {
        e.preventDefault();
        c.setPointerCapture(e.pointerId);
        const move = (ev: PointerEvent) => {
          const q = fromEvent(ev);
          points[i] = { ...points[i]!, x: q.x, a: q.a };
          render();
          emit();
        };
        const up = () => {
          c.removeEventListener('pointermove', move);
          c.removeEventListener('pointerup', up);
        };
        c.addEventListener('pointermove', move);
        c.addEventListener('pointerup', up);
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
        e.preventDefault();
        points[i] = next;
        render();
        emit();
        (svg.querySelectorAll('circle')[rank] as SVGCircleElement | undefined)?.focus();
      });
      svg.append(c);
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
