/**
 * Does the chosen device fit, phase by phase? The checks an interventionalist makes before an
 * Amplatzer septal occluder closure, on the plan's measurements:
 *
 * - sizing: the waist against the cycle's largest defect diameter. Without balloon sizing the
 *   usual choice is the largest diameter plus 0–4 mm (SIZING_MARGIN_MM); below it the device can
 *   embolize, far above it the discs splay and erode;
 * - the left-atrial disc against the septum's length through the defect: a disc longer than the
 *   septum cannot lie flat (it impinges on the atrial roof or the mitral annulus);
 * - erosion: where the aortic rim is deficient (< 5 mm) and the left-atrial disc reaches the
 *   aortic root (its edge beyond the septum's aortic end) — the erosion risk reported with
 *   oversized devices and deficient aortic rims;
 * - deficient rims (< 5 mm) anywhere in the cycle, and a device off the defect's centre.
 *
 * Pure.
 */
import { sizeForWaist, suggestSize, type OccluderSize } from '../occluder/catalogue.ts';
import type { CyclePlan } from './cycle.ts';
import { DEFICIENT_RIM_MM } from './rims.ts';
import { RIM_IDS, RIMS, type RimId } from '../schema/rims.ts';

/** Waist minus the cycle's largest diameter, mm: the usual range without balloon sizing. */
export const SIZING_MARGIN_MM: readonly [number, number] = [0, 4];
/** The margin a suggestion adds to the largest diameter (the middle of the range), mm. */
export const SUGGESTION_MARGIN_MM = 2;
/** A waist further than this from the defect's centre is off the defect, mm. */
export const OFF_CENTRE_MM = 3;

export type WarningId =
  'undersized' | 'oversized' | 'septal-length' | 'aortic-erosion' | 'deficient-rim' | 'off-centre';

export interface FitWarning {
  id: WarningId;
  severity: 'caution' | 'danger';
  /** The MR phases it holds at (0-based). */
  phases: number[];
  text: string;
}

export interface FitPhase {
  phase: number;
  /** Waist minus this phase's largest diameter, mm. */
  waistOverMm: number;
  /** Septal length minus the left-atrial disc's diameter, mm (negative: the disc is longer). */
  septumSpareMm: number;
  /** How far the left-atrial disc's edge stays short of the septum's aortic end, mm (negative: it reaches the aorta). */
  aorticClearanceMm: number | null;
  /** The device's waist centre from the defect's centre, in the septal plane, mm. */
  offCentreMm: number;
}

export interface FitReport {
  size: OccluderSize;
  /** The catalogue size for the cycle's largest diameter (+ SUGGESTION_MARGIN_MM). */
  suggestion: OccluderSize | null;
  /** The usual waist range for this defect, mm. */
  rangeMm: [number, number] | null;
  perPhase: FitPhase[];
  warnings: FitWarning[];
}

const phasesText = (ks: number[]) =>
  ks.length === 1 ? `phase ${ks[0]! + 1}` : `phases ${ks.map((k) => k + 1).join(', ')}`;

/**
 * `offset(k)`: the device's waist centre at phase k in that phase's septal frame (superior,
 * anterior, normal; mm) — [0, 0, 0] for a device placed in the defect and following it.
 */
export function checkFit(
  plan: CyclePlan,
  waistMm: number,
  offset: (phase: number) => readonly [number, number, number],
): FitReport {
  const size = sizeForWaist(waistMm);
  const largest = plan.largest;
  const perPhase: FitPhase[] = [];
  const at: Record<WarningId, number[]> = {
    undersized: [],
    oversized: [],
    'septal-length': [],
    'aortic-erosion': [],
    'deficient-rim': [],
    'off-centre': [],
  };
  const deficient = new Map<RimId, { min: number; phases: number[] }>();
  plan.phases.forEach((p, k) => {
    if (!p.ok) return;
    const o = offset(k);
    const offCentreMm = Math.hypot(o[0], o[1]);
    const waistOverMm = size.waistDiameterMm - p.maxDiameterMm;
    const septumSpareMm = p.septalLengthMm - size.laDiscDiameterMm;
    const theta = plan.rims.aorta.angle;
    const rim = p.rimsMm.aorta,
      edge = p.edgesMm.aorta;
    // The disc's reach towards the aorta from the defect's centre: its radius plus the device's
    // offset that way; the septum ends at edge + rim.
    const towards = o[0] * Math.cos(theta) + o[1] * Math.sin(theta);
    const aorticClearanceMm =
      rim === null || edge === null ? null : edge + rim - (size.laDiscDiameterMm / 2 + towards);
    perPhase.push({ phase: k, waistOverMm, septumSpareMm, aorticClearanceMm, offCentreMm });
    if (waistOverMm < SIZING_MARGIN_MM[0]) at.undersized.push(k);
    if (septumSpareMm < 0) at['septal-length'].push(k);
    if (
      rim !== null &&
      rim < DEFICIENT_RIM_MM &&
      aorticClearanceMm !== null &&
      aorticClearanceMm <= 0
    )
      at['aortic-erosion'].push(k);
    if (offCentreMm > OFF_CENTRE_MM) at['off-centre'].push(k);
    for (const id of RIM_IDS) {
      const r = p.rimsMm[id];
      if (r === null || r >= DEFICIENT_RIM_MM) continue;
      const d = deficient.get(id) ?? { min: Infinity, phases: [] };
      d.min = Math.min(d.min, r);
      d.phases.push(k);
      deficient.set(id, d);
    }
  });
  if (largest && size.waistDiameterMm - largest.maxDiameterMm > SIZING_MARGIN_MM[1])
    at.oversized.push(largest.phase);
  const warnings: FitWarning[] = [];
  const D = largest?.maxDiameterMm;
  const mm = (v: number) => `${v.toFixed(1)} mm`;
  const push = (id: WarningId, severity: FitWarning['severity'], text: string) =>
    at[id].length && warnings.push({ id, severity, phases: at[id], text });
  push(
    'undersized',
    'danger',
    `Undersized: the ${size.waistDiameterMm} mm waist is below the defect's largest diameter at ${phasesText(at.undersized)} (${mm(D ?? 0)} at most) — the device can embolize.`,
  );
  push(
    'oversized',
    'caution',
    `Oversized: the waist is ${mm(size.waistDiameterMm - (D ?? 0))} over the cycle's largest diameter (${mm(D ?? 0)}); the usual margin is ${SIZING_MARGIN_MM[0]}–${SIZING_MARGIN_MM[1]} mm — splayed discs and erosion.`,
  );
  push(
    'septal-length',
    'caution',
    `The left-atrial disc (${mm(size.laDiscDiameterMm)}) is longer than the septum through the defect at ${phasesText(at['septal-length'])} — it cannot lie flat (atrial roof, mitral annulus).`,
  );
  push(
    'aortic-erosion',
    'danger',
    `Erosion risk: the aortic rim is deficient and the left-atrial disc reaches the aortic root at ${phasesText(at['aortic-erosion'])}.`,
  );
  for (const [id, d] of deficient) {
    const name = RIMS.find((r) => r.id === id)!.name;
    warnings.push({
      id: 'deficient-rim',
      severity: 'caution',
      phases: d.phases,
      text: `${name} rim deficient (< ${DEFICIENT_RIM_MM} mm; ${mm(d.min)} at least) at ${phasesText(d.phases)}.`,
    });
  }
  push(
    'off-centre',
    'caution',
    `The device is more than ${OFF_CENTRE_MM} mm off the defect's centre at ${phasesText(at['off-centre'])}.`,
  );
  return {
    size,
    suggestion: D === undefined ? null : suggestSize(D, SUGGESTION_MARGIN_MM),
    rangeMm: D === undefined ? null : [D + SIZING_MARGIN_MM[0], D + SIZING_MARGIN_MM[1]],
    perPhase,
    warnings,
  };
}
