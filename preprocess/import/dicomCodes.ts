/**
 * Every coded concept the plan's DICOM objects use, written once (docs/dicom-export.md lists
 * them); the export writes them, the importer reads a SEG's segments by them (segmentChannel). Standard codes where DICOM defines one — DCM (PS3.16 Annex D), SNOMED CT (SCT), UCUM
 * units — each checked against the standard's tables (pydicom's PS3.16 concept dictionary);
 * the project's private scheme `99ATRIUM` where it does not: the five rims, the septal length,
 * the trigger delay, the device's dimensions, a fit warning, and the two masks that join two
 * structures (no SNOMED CT concept names "left atrium and aorta" or "right atrium and right
 * ventricle", and a segment must not claim a structure it exceeds).
 */
import { RIMS, type RimId } from '../../app/shared/schema/rims.ts';
import type { MASK_CHANNELS } from '../../app/shared/schema/channels.ts';

export interface Code {
  value: string;
  scheme: string;
  meaning: string;
}

/** A code as a Code Sequence item (naturalized). */
export const codeItem = (c: Code) => ({
  CodeValue: c.value,
  CodingSchemeDesignator: c.scheme,
  CodeMeaning: c.meaning,
});

const dcm = (value: string, meaning: string): Code => ({ value, scheme: 'DCM', meaning });
const sct = (value: string, meaning: string): Code => ({ value, scheme: 'SCT', meaning });
const ucum = (value: string, meaning: string): Code => ({ value, scheme: 'UCUM', meaning });

/** The project's private coding scheme (Coding Scheme Identification Sequence names it). */
export const PRIVATE_SCHEME = {
  designator: '99ATRIUM',
  name: 'Atrium ASD closure planning',
  organization: 'The Atrium project (docs/dicom-export.md)',
} as const;
const atrium = (value: string, meaning: string): Code => ({
  value,
  scheme: PRIVATE_SCHEME.designator,
  meaning,
});

export const DCM = {
  imagingMeasurementReport: dcm('126000', 'Imaging Measurement Report'),
  imagingMeasurements: dcm('126010', 'Imaging Measurements'),
  measurementGroup: dcm('125007', 'Measurement Group'),
  language: dcm('121049', 'Language of Content Item and Descendants'),
  observerType: dcm('121005', 'Observer Type'),
  person: dcm('121006', 'Person'),
  personObserverName: dcm('121008', 'Person Observer Name'),
  procedureReported: dcm('121058', 'Procedure reported'),
  trackingIdentifier: dcm('112039', 'Tracking Identifier'),
  trackingUid: dcm('112040', 'Tracking Unique Identifier'),
  finding: dcm('121071', 'Finding'),
  derivation: dcm('121401', 'Derivation'),
  algorithmName: dcm('111001', 'Algorithm Name'),
  algorithmVersion: dcm('111003', 'Algorithm Version'),
  comment: dcm('121106', 'Comment'),
  measurementFailure: dcm('114006', 'Measurement failure'),
  segmentation: dcm('113076', 'Segmentation'),
  sourceForProcessing: dcm('121322', 'Source image for image processing operation'),
} as const;

export const SCT = {
  mriOfHeart: sct('241620005', 'Magnetic resonance imaging of heart'),
  atrialSeptalDefect: sct('70142008', 'Atrial septal defect'),
  findingSite: sct('363698007', 'Finding Site'),
  interatrialSeptum: sct('58095006', 'Interatrial septum'),
  diameter: sct('81827009', 'Diameter'),
  area: sct('42798000', 'Area'),
  maximum: sct('56851009', 'Maximum'),
  minimum: sct('255605001', 'Minimum'),
  anatomicalStructure: sct('91723000', 'Anatomical Structure'),
  heart: sct('80891009', 'Heart'),
  leftAtrium: sct('82471001', 'Left atrium'),
  aorta: sct('15825003', 'Aorta'),
  lvMyocardium: sct('49848007', 'Left Ventricle Myocardium'),
  rightAtrium: sct('73829009', 'Right atrium'),
  rightVentricle: sct('53085002', 'Right ventricle'),
} as const;

export const UCUM = {
  mm: ucum('mm', 'millimeter'),
  mm2: ucum('mm2', 'square millimeter'),
  ms: ucum('ms', 'millisecond'),
} as const;

export const LANGUAGE_EN: Code = { value: 'en', scheme: 'RFC5646', meaning: 'English' };

/** Each rim by its name (schema/rims.ts): "Aortic rim", "SVC rim", … */
export const RIM_CODES = Object.fromEntries(
  RIMS.map((r) => [r.id, atrium(`RIM-${r.id.toUpperCase()}`, `${r.name} rim`)]),
) as Record<RimId, Code>;

export const ATRIUM = {
  triggerDelay: atrium('TRIGGER-DELAY', 'Trigger delay from the R wave'),
  septalLength: atrium('SEPTAL-LENGTH', 'Septal length through the defect'),
  plannedDevice: atrium('PLANNED-DEVICE', 'Planned closure device'),
  deviceFamily: atrium('DEVICE-FAMILY', 'Device family'),
  catalogueSize: atrium('CATALOGUE-SIZE', 'Catalogue size'),
  waistDiameter: atrium('WAIST-DIAMETER', 'Device waist diameter'),
  laDiscDiameter: atrium('LA-DISC', 'Left atrial disc diameter'),
  raDiscDiameter: atrium('RA-DISC', 'Right atrial disc diameter'),
  suggestedDevice: atrium('SUGGESTED-DEVICE', 'Suggested catalogue size'),
  fitWarning: atrium('FIT-WARNING', 'Fit warning'),
  leftAtriumAndAorta: atrium('LA-AORTA', 'Left atrium and aorta'),
  rightAtriumAndVentricle: atrium('RA-RV', 'Right atrium and right ventricle'),
} as const;

/** Each mask channel's segment: its type, and the SNOMED CT structures it covers. */
export const SEGMENT_CODES: Record<
  (typeof MASK_CHANNELS)[number]['id'],
  { type: Code; covers: readonly Code[] }
> = {
  laa: { type: ATRIUM.leftAtriumAndAorta, covers: [SCT.leftAtrium, SCT.aorta] },
  myo: { type: SCT.lvMyocardium, covers: [SCT.lvMyocardium] },
  rav: { type: ATRIUM.rightAtriumAndVentricle, covers: [SCT.rightAtrium, SCT.rightVentricle] },
};

/** A mask channel's id. */
export type MaskChannelId = keyof typeof SEGMENT_CODES;

/**
 * Which mask channel a SEG segment's Segmented Property Type fills: Atrium's own segment types,
 * and the SNOMED CT structures they cover where another program's SEG names those (a left
 * atrium and an aorta both go to the first mask, a right atrium and a right ventricle to the
 * third). SNOMED CT's older designator SRT is read as SCT. Null: a structure no mask holds.
 */
export function segmentChannel(type: { value: string; scheme: string }): MaskChannelId | null {
  const scheme = type.scheme === 'SRT' ? SCT.heart.scheme : type.scheme;
  const same = (c: Code) => c.value === type.value && c.scheme === scheme;
  for (const [id, codes] of Object.entries(SEGMENT_CODES))
    if (same(codes.type) || codes.covers.some(same)) return id as MaskChannelId;
  return null;
}

/** Every private code, for the Coding Scheme Identification and the docs' table. */
export const PRIVATE_CODES: readonly Code[] = [
  ...Object.values(RIM_CODES),
  ...Object.values(ATRIUM),
];

/** Every code the export writes, standard and private (docs/dicom-export.md lists each). */
export const ALL_CODES: readonly Code[] = [
  ...Object.values(DCM),
  ...Object.values(SCT),
  ...Object.values(UCUM),
  LANGUAGE_EN,
  ...PRIVATE_CODES,
];
