/**
 * The plan as a DICOM SR (Comprehensive SR Storage), DICOM's TID 1500 Measurement Report: the
 * observer (the report's author), the procedure reported (cardiac MR), and under Imaging
 * Measurements one TID 1501 Measurement Group per MR phase — its trigger delay, the defect's
 * largest and smallest caliper diameter and area, the five rims by name, the septal length —
 * and one for the planned device (family, catalogue size, waist and disc diameters, the
 * suggested size, every fit warning as TEXT). Built from the same `ReportInput` the HTML report
 * is written from, so the two cannot disagree. Codes: import/dicomCodes.ts, docs/dicom-export.md;
 * srRead.ts reads it back.
 * Values are written to 0.01 mm (the outline's edges are found to 0.01 mm, defect.ts). Pure.
 */
import type { NaturalDataset } from 'dcmjs';
import type { ReportInput } from '../../app/shared/plan/report.ts';
import type { PhasePlan } from '../../app/shared/plan/cycle.ts';
import { RIMS } from '../../app/shared/schema/rims.ts';
import { CATALOGUE } from '../../app/shared/occluder/catalogue.ts';
import {
  ATRIUM,
  codeItem,
  DCM,
  LANGUAGE_EN,
  RIM_CODES,
  SCT,
  UCUM,
  type Code,
} from '../import/dicomCodes.ts';
import {
  commonModules,
  decimal,
  newUid,
  SOFTWARE,
  sourceEvidence,
  triggerDelayMs,
  type ExportContext,
  type SeriesOf,
} from './dicomDataset.ts';

export const COMPREHENSIVE_SR = '1.2.840.10008.5.1.4.1.1.88.33';
export const DEVICE_FAMILY = 'Amplatzer Septal Occluder';

type Item = NaturalDataset;
type Relationship = 'CONTAINS' | 'HAS OBS CONTEXT' | 'HAS CONCEPT MOD';

const item = (rel: Relationship, type: string, concept: Code, rest: Item): Item => ({
  RelationshipType: rel,
  ValueType: type,
  ConceptNameCodeSequence: [codeItem(concept)],
  ...rest,
});
const text = (rel: Relationship, concept: Code, value: string) =>
  item(rel, 'TEXT', concept, { TextValue: value });
const coded = (rel: Relationship, concept: Code, value: Code) =>
  item(rel, 'CODE', concept, { ConceptCodeSequence: [codeItem(value)] });

/** A CONTAINER (separate items), with the template (TID) it follows where there is one. */
const container = (concept: Code, template: string | null, items: Item[]): Item => ({
  ValueType: 'CONTAINER',
  ConceptNameCodeSequence: [codeItem(concept)],
  ContinuityOfContent: 'SEPARATE',
  ...(template && {
    ContentTemplateSequence: [{ MappingResource: 'DCMR', TemplateIdentifier: template }],
  }),
  ContentSequence: items,
});

/** A measurement (TID 300): a NUM, or a NUM with no value and "Measurement failure". */
function num(concept: Code, value: number | null, unit: Code, modifiers: Item[] = []): Item {
  const ok = value !== null && Number.isFinite(value);
  return item('CONTAINS', 'NUM', concept, {
    MeasuredValueSequence: ok
      ? [{ NumericValue: decimal(value), MeasurementUnitsCodeSequence: [codeItem(unit)] }]
      : [],
    ...(ok ? {} : { NumericValueQualifierCodeSequence: [codeItem(DCM.measurementFailure)] }),
    ...(modifiers.length ? { ContentSequence: modifiers } : {}),
  });
}

/** A Person Name from a free-text name: DICOM's delimiters and control characters dropped. */
export function personName(name: string): string {
  const clean = name
    .replace(/[\p{Cc}\\]/gu, ' ')
    .replace(/\s+/g, ' ')
    .trim();
  return clean.slice(0, 64) || 'Unknown';
}

/** A measurement group (TID 1501) with its tracking identifier and a new tracking UID. */
function group(tracking: string, content: Item[]): Item {
  return {
    RelationshipType: 'CONTAINS',
    ...container(DCM.measurementGroup, '1501', [
      text('HAS OBS CONTEXT', DCM.trackingIdentifier, tracking),
      item('HAS OBS CONTEXT', 'UIDREF', DCM.trackingUid, { UID: newUid() }),
      ...content,
    ]),
  };
}

const ALGORITHM = [
  text('HAS CONCEPT MOD', DCM.algorithmName, SOFTWARE.model),
  text('HAS CONCEPT MOD', DCM.algorithmVersion, SOFTWARE.version),
];

/** One MR phase: the defect's measures, or why it was not measured. */
function phaseGroup(r: ReportInput, p: PhasePlan, k: number): Item {
  const ms = triggerDelayMs(r.study.phaseTimes[k] ?? 0, r.study.heartRateBpm);
  const head = [
    coded('CONTAINS', DCM.finding, SCT.atrialSeptalDefect),
    coded('HAS CONCEPT MOD', SCT.findingSite, SCT.interatrialSeptum),
    ...ALGORITHM,
    num(ATRIUM.triggerDelay, ms, UCUM.ms),
  ];
  const tracking = `MR phase ${k + 1} of ${r.plan.phases.length} (${decimal(ms, 1)} ms)`;
  if (!p.ok)
    return group(tracking, [...head, text('CONTAINS', DCM.comment, `Not measured: ${p.reason}`)]);
  const derived = (d: Code) => [coded('HAS CONCEPT MOD', DCM.derivation, d)];
  return group(tracking, [
    ...head,
    num(SCT.diameter, p.maxDiameterMm, UCUM.mm, derived(SCT.maximum)),
    num(SCT.diameter, p.minDiameterMm, UCUM.mm, derived(SCT.minimum)),
    num(SCT.area, p.areaMm2, UCUM.mm2),
    ...RIMS.map((x) => num(RIM_CODES[x.id], p.rimsMm[x.id], UCUM.mm)),
    ...(Number.isFinite(p.septalLengthMm)
      ? [num(ATRIUM.septalLength, p.septalLengthMm, UCUM.mm)]
      : []),
  ]);
}

/** The planned device: family, sizes, the suggestion, the fit warnings. */
function deviceGroup(r: ReportInput): Item {
  const d = r.device;
  const catalogue = CATALOGUE.find((c) => c.waistDiameterMm === d.waistMm)?.model;
  const suggestion = r.fit.suggestion?.model;
  return group('Planned device', [
    text('CONTAINS', ATRIUM.plannedDevice, d.model),
    text('CONTAINS', ATRIUM.deviceFamily, DEVICE_FAMILY),
    text(
      'CONTAINS',
      ATRIUM.catalogueSize,
      catalogue ?? `none: a ${decimal(d.waistMm, 1)} mm waist lies between catalogue sizes`,
    ),
    num(ATRIUM.waistDiameter, d.waistMm, UCUM.mm),
    num(ATRIUM.laDiscDiameter, d.laDiscMm, UCUM.mm),
    num(ATRIUM.raDiscDiameter, d.raDiscMm, UCUM.mm),
    ...(suggestion ? [text('CONTAINS', ATRIUM.suggestedDevice, suggestion)] : []),
    ...r.fit.warnings.map((w) => text('CONTAINS', ATRIUM.fitWarning, `${w.severity}: ${w.text}`)),
  ]);
}

/**
 * The report's author (reportBuilder.ts lists them first: the user who made the report, signed
 * with their identity key where the device has one).
 */
export const reportAuthor = (r: ReportInput): string => personName(r.participants[0]?.name ?? '');

/** The SR's content tree: the root container and everything under it. */
function content(r: ReportInput): Item {
  return container(DCM.imagingMeasurementReport, '1500', [
    coded('HAS CONCEPT MOD', DCM.language, LANGUAGE_EN),
    coded('HAS OBS CONTEXT', DCM.observerType, DCM.person),
    item('HAS OBS CONTEXT', 'PNAME', DCM.personObserverName, { PersonName: reportAuthor(r) }),
    coded('HAS CONCEPT MOD', DCM.procedureReported, SCT.mriOfHeart),
    {
      RelationshipType: 'CONTAINS',
      ...container(DCM.imagingMeasurements, null, [
        ...r.plan.phases.map((p, k) => phaseGroup(r, p, k)),
        deviceGroup(r),
      ]),
    },
  ]);
}

/** The Comprehensive SR data set of the plan. */
export function buildMeasurementReport(
  r: ReportInput,
  ctx: ExportContext,
  series: SeriesOf,
  instanceUid: string,
): NaturalDataset {
  const evidence = sourceEvidence(ctx);
  return {
    ...commonModules(ctx, series, { classUid: COMPREHENSIVE_SR, instanceUid }),
    ReferencedPerformedProcedureStepSequence: [],
    CompletionFlag: 'COMPLETE',
    // Verified needs a verifying observer who signs legally: the operator does that in the PACS.
    VerificationFlag: 'UNVERIFIED',
    PerformedProcedureCodeSequence: [],
    ...(evidence ? { CurrentRequestedProcedureEvidenceSequence: evidence } : {}),
    ...content(r),
  };
}
