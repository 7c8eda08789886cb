/**
 * The Closure plan section's lists: the per-phase measurements (deficient rims marked) and the
 * fit warnings for the chosen device. Pure DOM from the plan and the fit; planPanel.ts decides
 * when they are drawn.
 */
import type { FitReport } from '../../shared/plan/fit.ts';
import type { CyclePlan } from '../../shared/plan/cycle.ts';
import { DEFICIENT_RIM_MM } from '../../shared/plan/rims.ts';
import { RIMS } from '../../shared/schema/rims.ts';
import { el } from '../dom/dom.ts';

export const f1 = (v: number | null | undefined) =>
  v === null || v === undefined ? '–' : v.toFixed(1);

/** The folded table of every phase's measurements, and the body its rows go in. */
export function phaseTable(): { table: HTMLElement; body: HTMLElement } {
  const body = el('tbody');
  const head = ['Phase', 'R-R', 'Max', 'Min', 'Area', ...RIMS.map((r) => r.name)];
  const table = el(
    'details',
    { class: 'plan-table' },
    el('summary', {}, 'Per-phase measurements'),
    el(
      'table',
      {},
      el('thead', {}, el('tr', {}, ...head.map((h) => el('th', { scope: 'col' }, h)))),
      body,
    ),
  );
  return { table, body };
}

/** One row a phase: its R-R time, the defect's diameters and area, each rim (or why not measured). */
export function phaseRows(plan: CyclePlan, mrTimes: readonly number[]): HTMLElement[] {
  return plan.phases.map((ph, k) =>
    el(
      'tr',
      {},
      el('td', {}, String(k + 1)),
      el('td', {}, mrTimes[k]!.toFixed(2)),
      ...(ph.ok
        ? [
            el('td', {}, f1(ph.maxDiameterMm)),
            el('td', {}, f1(ph.minDiameterMm)),
            el('td', {}, ph.areaMm2.toFixed(0)),
            ...RIMS.map((r) => {
              const v = ph.rimsMm[r.id];
              const deficient = v !== null && v < DEFICIENT_RIM_MM;
              return el('td', deficient ? { class: 'deficient' } : {}, f1(v));
            }),
          ]
        : [el('td', { colspan: String(3 + RIMS.length) }, ph.reason)]),
    ),
  );
}

/** The fit warnings, most severe as the fit orders them, or the one line that there are none. */
export function warningItems(fit: FitReport | null): HTMLElement[] {
  if (!fit?.warnings.length)
    return [
      el(
        'li',
        { class: 'ok' },
        `No fit warnings for the ${fit?.size.waistDiameterMm ?? '–'} mm device.`,
      ),
    ];
  return fit.warnings.map((w) =>
    el('li', { class: `warning ${w.severity}`, 'data-warning': w.id }, w.text),
  );
}

/** The section's status once the plan is measured: the cycle's largest and smallest defect. */
export function planSummary(plan: CyclePlan, mrTimes: readonly number[]): string {
  const L = plan.largest;
  if (!L) {
    const why = plan.phases.find((x) => !x.ok);
    return `No defect measured: ${why && !why.ok ? why.reason : 'no phase'}.`;
  }
  const S = plan.smallest;
  return `Largest defect ${f1(L.maxDiameterMm)} × ${f1(L.minDiameterMm)} mm at phase ${L.phase + 1} (${mrTimes[L.phase]!.toFixed(2)} R-R); smallest ${f1(S?.maxDiameterMm)} mm at phase ${(S?.phase ?? 0) + 1}.`;
}
