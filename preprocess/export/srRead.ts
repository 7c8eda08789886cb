/**
 * The plan's SR read back (issue 32, part 5): a TID 1500 Measurement Report as srDocument.ts
 * writes it, parsed by dcmjs and walked by concept codes (import/dicomCodes.ts — the same table
 * the writer uses, so a renamed code cannot pass unnoticed), into the numbers the plan holds:
 * per MR phase its trigger delay, the defect's largest and smallest diameter and area, the five
 * rims by name and the septal length (or why it was not measured), and the planned device with
 * its warnings and the observer. Values come back as the SR holds them, to 0.01 mm.
 *
 * Refused with a message: bytes that are not DICOM, an object that is not a Comprehensive SR,
 * a report without its Imaging Measurements. Portable.
 */
import dcmjs, { type NaturalDataset } from 'dcmjs';
import { RIMS, type RimId } from '../../app/shared/schema/rims.ts';
import { ATRIUM, DCM, RIM_CODES, SCT, type Code } from '../import/dicomCodes.ts';
import { COMPREHENSIVE_SR } from './srDocument.ts';

export type SrPhase = { trackingId: string; triggerDelayMs: number | null } & (
  | {
      measured: true;
      maxDiameterMm: number | null;
      minDiameterMm: number | null;
      areaMm2: number | null;
      rimsMm: Record<RimId, number | null>;
      septalLengthMm: number | null;
    }
  | { measured: false; reason: string }
);

export interface SrDevice {
  model: string;
  family: string;
  catalogueSize: string;
  waistMm: number | null;
  laDiscMm: number | null;
  raDiscMm: number | null;
  suggestion: string | null;
  /** "caution: …", "danger: …", as the plan's fit warnings read. */
  warnings: string[];
}

export interface SrPlan {
  observer: string;
  phases: SrPhase[];
  device: SrDevice | null;
}

type Item = NaturalDataset;
const list = (v: unknown): Item[] => (Array.isArray(v) ? (v as Item[]) : v ? [v as Item] : []);
const first = (v: unknown): unknown => (Array.isArray(v) ? v[0] : v);

const conceptOf = (i: Item) => list(i.ConceptNameCodeSequence)[0];
const is = (i: Item, c: Code) => {
  const n = conceptOf(i);
  return n?.CodeValue === c.value && n?.CodingSchemeDesignator === c.scheme;
};
const children = (i: Item) => list(i.ContentSequence);
const find = (items: Item[], c: Code) => items.find((i) => is(i, c));

/** A NUM's value (null: no value, as a failed measurement is written). */
function numeric(i: Item | undefined): number | null {
  const m = list(i?.MeasuredValueSequence)[0];
  const v = first(m?.NumericValue);
  return v === undefined || v === null || v === '' ? null : Number(v);
}
const textOf = (i: Item | undefined) => String(first(i?.TextValue) ?? '');

/** The Diameter NUM whose Derivation modifier is `d` (Maximum or Minimum). */
function diameter(items: Item[], d: Code): number | null {
  const hit = items.find(
    (i) => is(i, SCT.diameter) && children(i).some((m) => is(m, DCM.derivation) && codeIs(m, d)),
  );
  return numeric(hit);
}
const codeIs = (i: Item, c: Code) => {
  const v = list(i.ConceptCodeSequence)[0];
  return v?.CodeValue === c.value && v?.CodingSchemeDesignator === c.scheme;
};

function phaseOf(items: Item[], trackingId: string): SrPhase {
  const triggerDelayMs = numeric(find(items, ATRIUM.triggerDelay));
  const comment = find(items, DCM.comment);
  if (comment && !find(items, SCT.diameter))
    return {
      trackingId,
      triggerDelayMs,
      measured: false,
      reason: textOf(comment).replace(/^Not measured: /, ''),
    };
  return {
    trackingId,
    triggerDelayMs,
    measured: true,
    maxDiameterMm: diameter(items, SCT.maximum),
    minDiameterMm: diameter(items, SCT.minimum),
    areaMm2: numeric(find(items, SCT.area)),
    rimsMm: Object.fromEntries(
      RIMS.map((r) => [r.id, numeric(find(items, RIM_CODES[r.id]))]),
    ) as Record<RimId, number | null>,
    septalLengthMm: numeric(find(items, ATRIUM.septalLength)),
  };
}

function deviceOf(items: Item[]): SrDevice {
  const t = (c: Code) => textOf(find(items, c));
  return {
    model: t(ATRIUM.plannedDevice),
    family: t(ATRIUM.deviceFamily),
    catalogueSize: t(ATRIUM.catalogueSize),
    waistMm: numeric(find(items, ATRIUM.waistDiameter)),
    laDiscMm: numeric(find(items, ATRIUM.laDiscDiameter)),
    raDiscMm: numeric(find(items, ATRIUM.raDiscDiameter)),
    suggestion: find(items, ATRIUM.suggestedDevice) ? t(ATRIUM.suggestedDevice) : null,
    warnings: items.filter((i) => is(i, ATRIUM.fitWarning)).map(textOf),
  };
}

/** A Part 10 file, naturalized; refused when dcmjs cannot read it. */
function parse(bytes: Uint8Array, name: string): NaturalDataset {
  const { DicomMessage, DicomMetaDictionary } = dcmjs.data;
  const buffer = bytes.buffer.slice(bytes.byteOffset, bytes.byteOffset + bytes.byteLength);
  try {
    return DicomMetaDictionary.naturalizeDataset(DicomMessage.readFile(buffer as ArrayBuffer).dict);
  } catch (e) {
    throw new Error(`${name}: not a readable DICOM file (${(e as Error).message})`);
  }
}

/** The plan's numbers from an SR written by srDocument.ts. */
export function readPlanSr(bytes: Uint8Array, name = 'sr.dcm'): SrPlan {
  const ds = parse(bytes, name);
  if (ds.SOPClassUID !== COMPREHENSIVE_SR)
    throw new Error(`${name}: not a Comprehensive SR (SOP class ${String(ds.SOPClassUID)})`);
  const root = children(ds);
  const measurements = find(root, DCM.imagingMeasurements);
  if (!is(ds, DCM.imagingMeasurementReport) || !measurements)
    throw new Error(`${name}: not a TID 1500 Imaging Measurement Report with its measurements`);
  const observer = first(find(root, DCM.personObserverName)?.PersonName);
  const out: SrPlan = {
    observer: String((observer as { Alphabetic?: string })?.Alphabetic ?? observer ?? ''),
    phases: [],
    device: null,
  };
  for (const g of children(measurements).filter((i) => is(i, DCM.measurementGroup))) {
    const items = children(g);
    const trackingId = textOf(find(items, DCM.trackingIdentifier));
    if (find(items, ATRIUM.plannedDevice)) out.device = deviceOf(items);
    else out.phases.push(phaseOf(items, trackingId));
  }
  return out;
}
