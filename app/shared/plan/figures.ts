/**
 * The plan's figures as SVG text, the same in the page and in the report: the defect's diameters
 * over the cycle (the device's waist and the usual sizing band over them, the phase on screen
 * marked, the largest named, warnings' phases flagged), and the en-face septal diagram (the
 * septum seen from the right atrium, superior up, anterior right: its outline, the defect's,
 * each rim with its length, the device's waist and left-atrial disc). Presentation attributes
 * only (no style attributes: the page's CSP has no 'unsafe-inline'). Pure.
 */
import type { CyclePlan, PhasePlan } from './cycle.ts';
import type { FitReport } from './fit.ts';
import { DEFICIENT_RIM_MM } from './rims.ts';
import { RIMS } from '../schema/rims.ts';

const f1 = (v: number) => v.toFixed(1);
const esc = (s: string) =>
  s.replace(/[<>&"]/g, (c) => ({ '<': '&lt;', '>': '&gt;', '&': '&amp;', '"': '&quot;' })[c]!);

export const COLORS = {
  max: '#d9480f',
  min: '#1971c2',
  waist: '#2b8a3e',
  band: '#d3f9d8',
  danger: '#c92a2a',
  septum: '#e9ecef',
  defect: '#495057',
  ink: '#212529',
} as const;

export function cyclePlotSvg(
  plan: CyclePlan,
  fit: FitReport | null,
  current: number | null,
  /** `axis`: the phase axis's name ("MR phase", "CT phase"). */
  { width = 340, height = 170, axis = 'MR phase' } = {},
): string {
  const ok = plan.phases.map((p, k) => ({ p, k })).filter((x) => x.p.ok) as {
    p: Extract<PhasePlan, { ok: true }>;
    k: number;
  }[];
  const n = plan.phases.length;
  const pad = { l: 34, r: 10, t: 12, b: 26 };
  const w = width - pad.l - pad.r,
    h = height - pad.t - pad.b;
  const values = ok.flatMap((x) => [x.p.maxDiameterMm, x.p.minDiameterMm]);
  if (fit) values.push(fit.size.waistDiameterMm, ...(fit.rangeMm ?? []));
  const lo = Math.floor(Math.min(...values, 40) / 2) * 2 - 2,
    hi = Math.ceil(Math.max(...values, 0) / 2) * 2 + 2;
  const x = (k: number) => pad.l + (n > 1 ? (k / (n - 1)) * w : w / 2);
  const y = (mm: number) => pad.t + h - ((mm - lo) / (hi - lo || 1)) * h;
  const line = (vals: { k: number; v: number }[]) =>
    vals.map((d, i) => `${i ? 'L' : 'M'}${x(d.k).toFixed(1)},${y(d.v).toFixed(1)}`).join('');
  const parts: string[] = [];
  parts.push(
    `<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 ${width} ${height}" width="${width}" height="${height}" role="img" aria-label="The defect’s diameters over the cardiac cycle" font-family="sans-serif" font-size="10">`,
  );
  if (fit?.rangeMm)
    parts.push(
      `<rect class="band" x="${pad.l}" y="${y(fit.rangeMm[1]).toFixed(1)}" width="${w}" height="${(y(fit.rangeMm[0]) - y(fit.rangeMm[1])).toFixed(1)}" fill="${COLORS.band}"/>`,
    );
  for (let v = lo; v <= hi; v += hi - lo > 16 ? 4 : 2)
    parts.push(
      `<line x1="${pad.l}" x2="${pad.l + w}" y1="${y(v).toFixed(1)}" y2="${y(v).toFixed(1)}" stroke="#dee2e6"/><text x="${pad.l - 4}" y="${(y(v) + 3).toFixed(1)}" text-anchor="end">${v}</text>`,
    );
  for (let k = 0; k < n; k += n > 10 ? 2 : 1)
    parts.push(
      `<text x="${x(k).toFixed(1)}" y="${pad.t + h + 12}" text-anchor="middle">${k + 1}</text>`,
    );
  parts.push(
    `<text x="${pad.l + w / 2}" y="${height - 2}" text-anchor="middle">${axis}</text><text x="10" y="${pad.t + h / 2}" transform="rotate(-90 10 ${pad.t + h / 2})" text-anchor="middle">mm</text>`,
  );
  if (fit)
    parts.push(
      `<line class="waist" x1="${pad.l}" x2="${pad.l + w}" y1="${y(fit.size.waistDiameterMm).toFixed(1)}" y2="${y(fit.size.waistDiameterMm).toFixed(1)}" stroke="${COLORS.waist}" stroke-width="1.5" stroke-dasharray="5 3"/>`,
    );
  parts.push(
    `<path class="max" d="${line(ok.map((d) => ({ k: d.k, v: d.p.maxDiameterMm })))}" fill="none" stroke="${COLORS.max}" stroke-width="2"/>`,
    `<path class="min" d="${line(ok.map((d) => ({ k: d.k, v: d.p.minDiameterMm })))}" fill="none" stroke="${COLORS.min}" stroke-width="1.5" stroke-dasharray="3 2"/>`,
  );
  const flagged = new Set(
    (fit?.warnings ?? []).filter((v) => v.severity === 'danger').flatMap((v) => v.phases),
  );
  for (const k of flagged)
    parts.push(
      `<circle class="flag" cx="${x(k).toFixed(1)}" cy="${pad.t + h - 3}" r="3" fill="${COLORS.danger}"/>`,
    );
  if (plan.largest) {
    const L = plan.largest;
    parts.push(
      `<circle cx="${x(L.phase).toFixed(1)}" cy="${y(L.maxDiameterMm).toFixed(1)}" r="3.5" fill="${COLORS.max}"/><text class="largest" x="${Math.min(x(L.phase), pad.l + w - 60).toFixed(1)}" y="${(y(L.maxDiameterMm) - 6).toFixed(1)}">largest ${f1(L.maxDiameterMm)} mm</text>`,
    );
  }
  if (current !== null && current >= 0 && current < n)
    parts.push(
      `<line class="current" x1="${x(current).toFixed(1)}" x2="${x(current).toFixed(1)}" y1="${pad.t}" y2="${pad.t + h}" stroke="${COLORS.ink}" stroke-width="1"/>`,
    );
  parts.push('</svg>');
  return parts.join('');
}

/**
 * The en-face diagram at one phase. `device`: the waist centre's offset in the septal frame
 * (superior, anterior, mm) and the waist and left-atrial disc diameters; null: no device.
 */
export function septalDiagramSvg(
  plan: CyclePlan,
  phase: number,
  device: { offset: readonly number[]; waistMm: number; laDiscMm: number } | null,
  { size = 260 } = {},
): string {
  const p = plan.phases[phase];
  const head = `<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 ${size} ${size}" width="${size}" height="${size}" role="img" aria-label="En-face septal diagram, phase ${phase + 1}" font-family="sans-serif" font-size="10">`;
  if (!p?.ok)
    return `${head}<text x="${size / 2}" y="${size / 2}" text-anchor="middle">${esc(p ? p.reason : 'not measured')}</text></svg>`;
  const reach = Math.max(
    ...p.septumOutline.map(([u, v]) => Math.hypot(u, v)),
    device ? device.laDiscMm / 2 + Math.hypot(device.offset[0]!, device.offset[1]!) : 0,
    10,
  );
  const s = (size / 2 - 44) / reach; // room for the rims' labels
  // Seen from the right atrium: anterior to the right, superior up.
  const X = (u: number, v: number) => (size / 2 + v * s).toFixed(1);
  const Y = (u: number, _v: number) => (size / 2 - u * s).toFixed(1);
  const poly = (pts: readonly [number, number][]) =>
    pts.map(([u, v], i) => `${i ? 'L' : 'M'}${X(u, v)},${Y(u, v)}`).join('') + 'Z';
  const parts = [head];
  parts.push(
    `<path class="septum" d="${poly(p.septumOutline)}" fill="${COLORS.septum}" stroke="#adb5bd"/>`,
    `<path class="defect" d="${poly(p.outline)}" fill="${COLORS.defect}"/>`,
  );
  for (const r of RIMS) {
    const th = plan.rims[r.id].angle;
    const edge = p.edgesMm[r.id],
      len = p.rimsMm[r.id];
    if (edge === null) continue;
    const end = edge + (len ?? 0);
    const [cu, cv] = [Math.cos(th), Math.sin(th)];
    const bad = len !== null && len < DEFICIENT_RIM_MM;
    const colour = bad ? COLORS.danger : COLORS.ink;
    parts.push(
      `<line class="rim" data-rim="${r.id}" x1="${X(edge * cu, edge * cv)}" y1="${Y(edge * cu, edge * cv)}" x2="${X(end * cu, end * cv)}" y2="${Y(end * cu, end * cv)}" stroke="${colour}" stroke-width="2"/>`,
    );
    const lu = (end + 4 / s) * cu,
      lv = (end + 4 / s) * cv;
    const anchor = cv > 0.3 ? 'start' : cv < -0.3 ? 'end' : 'middle';
    parts.push(
      `<text x="${X(lu, lv)}" y="${(+Y(lu, lv) + 3).toFixed(1)}" text-anchor="${anchor}" fill="${colour}">${esc(r.name)} ${len === null ? '–' : f1(len)}</text>`,
    );
  }
  if (device) {
    const [du, dv] = [device.offset[0]!, device.offset[1]!];
    parts.push(
      `<circle class="la-disc" cx="${X(du, dv)}" cy="${Y(du, dv)}" r="${((device.laDiscMm / 2) * s).toFixed(1)}" fill="none" stroke="${COLORS.waist}" stroke-dasharray="4 3"/>`,
      `<circle class="waist" cx="${X(du, dv)}" cy="${Y(du, dv)}" r="${((device.waistMm / 2) * s).toFixed(1)}" fill="none" stroke="${COLORS.waist}" stroke-width="1.5"/>`,
    );
  }
  parts.push(
    `<text x="4" y="12">superior ↑</text><text x="${size - 4}" y="${size - 4}" text-anchor="end">anterior →</text><text x="4" y="${size - 4}">phase ${phase + 1}, from the RA</text>`,
    '</svg>',
  );
  return parts.join('');
}
