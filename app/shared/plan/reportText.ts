/**
 * The plan report's words, numbers and figures, once: the HTML page (report.ts) and the PDF the
 * app sends to the PACS (reportPdf.ts) both lay out what these return, so the two can never say
 * different things. Plain text (nothing escaped: each writer escapes or encodes for its own
 * format). Pure.
 */
import type { CyclePlan } from './cycle.ts';
import type { FitReport } from './fit.ts';
import { cyclePlotSvg, septalDiagramSvg } from './figures.ts';
import { DEFICIENT_RIM_MM } from './rims.ts';
import { RIMS } from '../schema/rims.ts';
import { channelName } from '../schema/channels.ts';
import type { Scanner } from '../schema/ctValues.ts';

/** What the report calls the study's primary image: "MR", or "CT" (channels.ts). */
const imageName = (r: ReportInput) => channelName('mr', r.study.scanner);

export const f1 = (v: number | null | undefined) =>
  v === null || v === undefined ? '–' : v.toFixed(1);
const vec = (v: readonly number[], d = 1) => `(${v.map((x) => x.toFixed(d)).join(', ')})`;

/** What a report is made of (the page's reportBuilder.ts, tests/support/planInput.ts in Node). */
export interface ReportInput {
  generatedAt: string;
  app: string;
  study: {
    label: string;
    /** The study's identity: the sha256 of its manifest. */
    checksum: string;
    mrPhases: number;
    phaseTimes: readonly number[];
    heartRateBpm: number;
    /** The primary image's scanner (absent: MR); the report names the image by it. */
    scanner?: Scanner;
  };
  participants: { name: string; role: string; fingerprint: string | null }[];
  device: {
    model: string;
    waistMm: number;
    laDiscMm: number;
    raDiscMm: number;
    frame: 'world' | 'septum';
    /** World position (mm) and axis at end-diastole. */
    positionMm: readonly number[];
    axis: readonly number[];
    /** The waist centre's offset from the defect's centre at end-diastole (superior, anterior, normal; mm). */
    offsetMm: readonly number[];
    cableAttached: boolean;
    visible: boolean;
  };
  plan: CyclePlan;
  fit: FitReport;
  endDiastole: number;
  endSystole: number;
  /** The app's own renders: label, phase, image data URL (JPEG, quality 0.92). */
  views: { label: string; phase: number; png: string }[];
  comments: {
    author: string;
    verified: string;
    time: string;
    phase: number;
    text: string;
    status: string;
    replies: { author: string; verified: string; time: string; text: string; status: string }[];
  }[];
}

export const REPORT_TITLE = 'ASD closure plan';

/** The study in one line, and where the report came from. */
export const studyLine = (r: ReportInput) =>
  `${r.study.label} · ${r.study.mrPhases} ${imageName(r)} phases · ${r.study.heartRateBpm} bpm`;
export const provenanceLine = (r: ReportInput) =>
  `Study package sha256 ${r.study.checksum} · generated ${r.generatedAt} by ${r.app}`;

/** The summary: the largest defect (the emphasised part), the smallest, the device. */
export function summaryText(r: ReportInput): { largest: string; rest: string; device: string } {
  const { plan, fit } = r;
  const L = plan.largest;
  const largest = L
    ? `Largest defect ${f1(L.maxDiameterMm)} × ${f1(L.minDiameterMm)} mm at phase ${L.phase + 1} (${(r.study.phaseTimes[L.phase] ?? 0).toFixed(2)} R-R)`
    : 'No defect measured';
  const rest = plan.smallest
    ? `; smallest ${f1(plan.smallest.maxDiameterMm)} mm at phase ${plan.smallest.phase + 1}.`
    : '.';
  const suggested = fit.suggestion
    ? ` · suggested ${fit.suggestion.model ?? ''} (largest + 2 mm; usual waist ${f1(fit.rangeMm?.[0])}–${f1(fit.rangeMm?.[1])} mm)`
    : '';
  return { largest, rest, device: `Device: ${r.device.model}${suggested}.` };
}

/** The device and its pose, two sentences. */
export function devicePose(r: ReportInput): [string, string] {
  const d = r.device;
  return [
    `${d.model}: waist ${f1(d.waistMm)} mm, left-atrial disc ${f1(d.laDiscMm)} mm, right-atrial disc ${f1(d.raDiscMm)} mm; cable ${d.cableAttached ? 'attached' : 'detached'}; ${d.visible ? 'shown' : 'hidden'}.`,
    `${d.frame === 'septum' ? 'Follows the septum at the defect through the cycle' : 'Pinned in space'}; at end-diastole its waist centre is at ${vec(d.positionMm)} mm (LPS), axis ${vec(d.axis, 3)}, ${f1(Math.hypot(d.offsetMm[0]!, d.offsetMm[1]!))} mm from the defect's centre in the septal plane.`,
  ];
}

/** What the fit-warnings section says when there are none. */
export const noWarningsText = (r: ReportInput) =>
  `No fit warnings for the ${r.fit.size.waistDiameterMm} mm device.`;

/** The per-phase table's columns. */
export const PHASE_COLUMNS = [
  'Phase',
  'R-R',
  'Max mm',
  'Min mm',
  'Area mm²',
  ...RIMS.map((x) => x.name),
  'Septum mm',
] as const;

export type PhaseRow = { phase: string; rr: string } & (
  | { reason: string }
  | { cells: string[]; /** per rim (RIMS order): under DEFICIENT_RIM_MM */ deficient: boolean[] }
);

/** One row a phase: its number (ED, ES marked), R-R, then the measures or why there are none. */
export function phaseRows(r: ReportInput): PhaseRow[] {
  return r.plan.phases.map((p, k) => {
    const phase = `${k + 1}${k === r.endDiastole ? ' ED' : k === r.endSystole ? ' ES' : ''}`;
    const rr = (r.study.phaseTimes[k] ?? 0).toFixed(2);
    if (!p.ok) return { phase, rr, reason: p.reason };
    const rims = RIMS.map((x) => p.rimsMm[x.id]);
    return {
      phase,
      rr,
      cells: [
        f1(p.maxDiameterMm),
        f1(p.minDiameterMm),
        p.areaMm2.toFixed(0),
        ...rims.map(f1),
        f1(p.septalLengthMm),
      ],
      deficient: rims.map((v) => v !== null && v < DEFICIENT_RIM_MM),
    };
  });
}

export const RIMS_NOTE = `Rims in mm (deficient under ${DEFICIENT_RIM_MM} mm). Each rim runs in the septal plane from the defect's edge to where the septum ends:`;

/** Where each rim's direction came from, one line a rim. */
export function rimSources(r: ReportInput): string[] {
  return RIMS.map((x) => {
    const s = r.plan.rims[x.id];
    const from =
      s.source === 'placed'
        ? `a landmark placed at phase ${s.phase + 1}`
        : s.source === 'study'
          ? 'the study’s landmark'
          : 'the patient’s axes (no landmark)';
    return `${x.name}: towards ${x.landmark}, from ${from}`;
  });
}

/** A device view's caption. */
export const viewCaption = (r: ReportInput, v: ReportInput['views'][number]) =>
  `${v.label} · phase ${v.phase + 1}${v.phase === r.endDiastole ? ' (ED)' : v.phase === r.endSystole ? ' (ES)' : ''}`;

/** A comment's line under its author: verification, time, phase (threads only), status. */
export const commentMeta = (c: {
  verified: string;
  time: string;
  phase?: number;
  status: string;
}) =>
  `${c.verified} · ${c.time}${c.phase !== undefined ? ` · phase ${c.phase + 1}` : ''}${c.status !== 'open' ? ` · ${c.status}` : ''}`;

/** The report's last words: how it was measured, from what. */
export const footer = (r: ReportInput) =>
  `Measured from the study's masks and ${imageName(r)} by Atrium's planner: the septal plane where the atrial masks meet, the defect as the blood-bright part of the septum, its diameters as caliper widths of its outline, rims along each landmark's direction. A planning aid, not a diagnosis: the operator confirms every measure on the images.`;

/**
 * The report's figures as SVG: the defect through the cycle, and the en-face rim diagram at
 * end-diastole and, where it is another phase, at the largest defect.
 */
export function reportFigures(r: ReportInput): {
  cycle: string;
  rims: { phase: number; svg: string }[];
} {
  const { plan, device } = r;
  const deviceSvg = (k: number) =>
    septalDiagramSvg(
      plan,
      k,
      device.visible
        ? { offset: device.offsetMm, waistMm: device.waistMm, laDiscMm: device.laDiscMm }
        : null,
    );
  const phases = [r.endDiastole];
  if (plan.largest && plan.largest.phase !== r.endDiastole) phases.push(plan.largest.phase);
  return {
    cycle: cyclePlotSvg(plan, r.fit, null, { axis: `${imageName(r)} phase` }),
    rims: phases.map((phase) => ({ phase, svg: deviceSvg(phase) })),
  };
}
