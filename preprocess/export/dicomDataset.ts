/**
 * What the plan's three DICOM objects share: new UIDs, the patient and study modules (read back
 * from the PACS at export time, never from the package), the series and equipment modules, the
 * SOP common module, and Part 10 encoding by dcmjs (Explicit VR Little Endian; ASCII, else UTF-8). Portable.
 */
import dcmjs, { type NaturalDataset } from 'dcmjs';
import type { PacsSourceInstance, PacsStudyModules } from '../../app/shared/pacsContract.ts';
import { PRIVATE_SCHEME } from '../import/dicomCodes.ts';

/** Explicit VR Little Endian: every reader takes it; Orthanc stores it as it is. */
export const EXPLICIT_LE = '1.2.840.10008.1.2.1';
/** Our implementation's UID (a UUID drawn once, under 2.25) and version name. */
export const IMPLEMENTATION_UID = '2.25.281433128503389015060812259788055825221';
export const IMPLEMENTATION_VERSION = 'ATRIUM_0_1';
export const SOFTWARE = {
  manufacturer: 'Atrium',
  model: 'Atrium ASD closure planner',
  version: '0.1.0',
  /** The Enhanced General Equipment module's type 1 serial: the software has one build, not a unit. */
  serial: 'ATRIUM-SOFTWARE',
} as const;

/**
 * A new UID under the 2.25 root: a random (version 4) UUID as one decimal integer (PS3.5 B.2),
 * from the platform's cryptographic generator — 122 random bits, so two never collide (dcmjs's
 * own `uid()` draws from Math.random).
 */
export function newUid(): string {
  return `2.25.${BigInt(`0x${randomUuidHex()}`).toString(10)}`;
}

/**
 * A version 4 UUID's 32 hex digits from getRandomValues (RFC 9562 §5.4): crypto.randomUUID is
 * offered on secure pages only, and the browser build may be served over plain HTTP on a
 * hospital's network.
 */
export function randomUuidHex(): string {
  const b = crypto.getRandomValues(new Uint8Array(16));
  b[6] = (b[6]! & 0x0f) | 0x40; // version 4
  b[8] = (b[8]! & 0x3f) | 0x80; // the RFC's variant
  return [...b].map((x) => x.toString(16).padStart(2, '0')).join('');
}

/**
 * The patient module and the general study module as the PACS holds them (the IPC contract's
 * shape, written once: the desktop's main reads them for the page).
 */
export type StudyModules = PacsStudyModules;

/** Patient module attributes copied from the PACS (type 2: present, maybe empty). */
export const PATIENT_KEYWORDS = [
  'PatientName',
  'PatientID',
  'IssuerOfPatientID',
  'PatientBirthDate',
  'PatientSex',
] as const;
export const STUDY_KEYWORDS = [
  'StudyDate',
  'StudyTime',
  'ReferringPhysicianName',
  'StudyID',
  'AccessionNumber',
  'StudyDescription',
] as const;

/** A study of our own (no source study): a new UID, an empty patient module. */
export function newStudyModules(now: Date): StudyModules {
  const { date, time } = dicomDateTime(now);
  return {
    studyInstanceUid: newUid(),
    patient: {},
    study: { StudyDate: date, StudyTime: time, StudyDescription: 'ASD closure plan (Atrium)' },
  };
}

/** DICOM DA and TM in UTC (the objects carry TimezoneOffsetFromUTC +0000). */
export function dicomDateTime(d: Date): { date: string; time: string } {
  const iso = d.toISOString(); // 2026-01-31T12:34:56.789Z
  return {
    date: iso.slice(0, 10).replace(/-/g, ''),
    time: iso.slice(11, 19).replace(/:/g, '') + '.' + iso.slice(20, 23),
  };
}

/** A decimal string (DS holds 16 characters): fixed decimals, no "-0". */
export const decimal = (v: number, digits = 2): string => {
  const s = v.toFixed(digits);
  return /^-0(\.0*)?$/.test(s) ? s.slice(1) : s;
};

/** A phase's trigger delay from the R wave, ms: its R-R fraction at the study's heart rate. */
export const triggerDelayMs = (phaseTime: number, heartRateBpm: number) =>
  (phaseTime * 60_000) / heartRateBpm;

/** What one object's series is. */
export interface SeriesOf {
  modality: 'SR' | 'SEG' | 'DOC';
  uid: string;
  number: number;
  description: string;
}

/** Patient, study, series, equipment and SOP common modules for one new instance. */
export function commonModules(
  ctx: { modules: StudyModules; now: Date },
  series: SeriesOf,
  sop: { classUid: string; instanceUid: string },
): NaturalDataset {
  const { date, time } = dicomDateTime(ctx.now);
  const patient = Object.fromEntries(
    PATIENT_KEYWORDS.map((k) => [k, ctx.modules.patient[k] ?? '']),
  );
  const study = Object.fromEntries(STUDY_KEYWORDS.map((k) => [k, ctx.modules.study[k] ?? '']));
  if (!ctx.modules.patient.IssuerOfPatientID) delete patient.IssuerOfPatientID; // type 3
  if (!ctx.modules.study.StudyDescription) delete study.StudyDescription; // type 3
  return {
    SOPClassUID: sop.classUid,
    SOPInstanceUID: sop.instanceUid,
    InstanceCreationDate: date,
    InstanceCreationTime: time,
    TimezoneOffsetFromUTC: '+0000',
    ...patient,
    StudyInstanceUID: ctx.modules.studyInstanceUid,
    ...study,
    Modality: series.modality,
    SeriesInstanceUID: series.uid,
    SeriesNumber: String(series.number),
    SeriesDescription: series.description,
    SeriesDate: date,
    SeriesTime: time,
    Manufacturer: SOFTWARE.manufacturer,
    ManufacturerModelName: SOFTWARE.model,
    SoftwareVersions: SOFTWARE.version,
    DeviceSerialNumber: SOFTWARE.serial,
    InstanceNumber: '1',
    ContentDate: date,
    ContentTime: time,
    CodingSchemeIdentificationSequence: [
      {
        CodingSchemeDesignator: PRIVATE_SCHEME.designator,
        CodingSchemeName: PRIVATE_SCHEME.name,
        CodingSchemeResponsibleOrganization: PRIVATE_SCHEME.organization,
      },
    ],
  };
}

/** Whether any text in a data set (nested sequences included) is outside ASCII. */
function hasNonAscii(v: unknown): boolean {
  if (typeof v === 'string') return /[^\x20-\x7e\r\n\t]/.test(v);
  if (Array.isArray(v)) return v.some(hasNonAscii);
  if (v && typeof v === 'object' && !(v instanceof ArrayBuffer))
    return Object.values(v).some(hasNonAscii);
  return false;
}

/**
 * A data set as a Part 10 file: preamble, file meta information, Explicit VR Little Endian.
 * Its text is the default repertoire (ASCII) where it can be — what every archive reads — and
 * UTF-8 (ISO_IR 192) where a name or a word needs more.
 */
export function encodePart10(ds: NaturalDataset): Uint8Array {
  const { DicomDict, DicomMetaDictionary } = dcmjs.data;
  const meta = DicomMetaDictionary.denaturalizeDataset({
    FileMetaInformationVersion: new Uint8Array([0, 1]).buffer,
    MediaStorageSOPClassUID: ds.SOPClassUID,
    MediaStorageSOPInstanceUID: ds.SOPInstanceUID,
    TransferSyntaxUID: EXPLICIT_LE,
    ImplementationClassUID: IMPLEMENTATION_UID,
    ImplementationVersionName: IMPLEMENTATION_VERSION,
  });
  const dict = new DicomDict(meta);
  const charset = hasNonAscii(ds) ? { SpecificCharacterSet: 'ISO_IR 192' } : {};
  dict.dict = DicomMetaDictionary.denaturalizeDataset({ ...charset, ...ds });
  return new Uint8Array(dict.write());
}

/** One instance of the source MR series, as its metadata (WADO-RS) describes it. */
export type SourceInstance = PacsSourceInstance;

/** Where the objects go and what they refer to. */
export interface ExportContext {
  modules: StudyModules;
  now: Date;
  /** The source MR series (the package's `source` block), with its instances where the PACS gave them. */
  source: {
    seriesInstanceUid: string;
    frameOfReferenceUid?: string;
    instances: SourceInstance[] | null;
  } | null;
}

/** The Hierarchical SOP Instance Reference of the source series (evidence, references), or null. */
export function sourceEvidence(ctx: ExportContext): NaturalDataset[] | null {
  const s = ctx.source;
  if (!s?.instances?.length) return null;
  return [
    {
      StudyInstanceUID: ctx.modules.studyInstanceUid,
      ReferencedSeriesSequence: [
        {
          SeriesInstanceUID: s.seriesInstanceUid,
          ReferencedSOPSequence: s.instances.map((i) => ({
            ReferencedSOPClassUID: i.classUid,
            ReferencedSOPInstanceUID: i.instanceUid,
          })),
        },
      ],
    },
  ];
}
