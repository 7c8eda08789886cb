/**
 * A small DICOM Part 10 writer (`npm run pacs:demo`'s cine and ultrasound, the importer's and
 * DICOMweb tests): Explicit VR Little Endian, one 16-bit monochrome frame, the geometry and
 * timing tags the importer reads (and the SOP class and frame count a multi-frame file carries;
 * the elements and sequences studyUltrasound.ts's Enhanced US Volume is made of). No patient
 * tags unless a caller gives them (the demo's made-up patient, the tests'). Real files for the
 * real readers, written the way a scanner's are.
 */
import { writeFileSync } from 'node:fs';

export interface DicomSlice {
  rows: number;
  columns: number;
  position: [number, number, number];
  orientation?: [number, number, number, number, number, number];
  pixelSpacing?: [number, number];
  sliceThickness?: number;
  triggerTimeMs?: number;
  heartRateBpm?: number;
  /** NominalInterval (0018,1062): the R-R interval, ms. */
  nominalIntervalMs?: number;
  instance: number;
  seriesUid?: string;
  seriesNumber?: number;
  seriesDescription?: string;
  /** Patient tags, for the tests that check a package never carries them (DICOMweb). */
  patientName?: string;
  patientId?: string;
  frameOfReferenceUid?: string;
  sopClass?: string;
  frames?: number;
  /** Modality (0008,0060): MR unless given; CT slices are CT Image Storage unless `sopClass`. */
  modality?: 'MR' | 'CT';
  /** The modality LUT, RescaleIntercept/Slope (0028,1052/1053): HU = slope · stored + intercept. */
  rescale?: { intercept: number; slope: number };
  pixels: Uint16Array;
}

/** The study every file written here belongs to (made up, under 1.2.826.0.1.3680043.9.7777). */
export const STUDY_UID = '1.2.826.0.1.3680043.9.7777.1';
const MR_STORAGE = '1.2.840.10008.5.1.4.1.1.4';
const CT_STORAGE = '1.2.840.10008.5.1.4.1.1.2';
const EXPLICIT_LE = '1.2.840.10008.1.2.1';
const IMPLICIT_LE = '1.2.840.10008.1.2';
const LONG_VR = new Set(['OB', 'OW', 'OF', 'SQ', 'UT', 'UN']);

/** Set while a data set is written implicit VR little endian (tag, 4-byte length, value). */
let implicitVR = false;
/** Run `write` with data sets written implicit VR little endian. */
export function withImplicitVR(on: boolean, write: () => void): void {
  implicitVR = on;
  try {
    write();
  } finally {
    implicitVR = false;
  }
}

export function element(group: number, el: number, vr: string, value: Buffer): Buffer {
  const pad =
    value.length % 2 ? Buffer.concat([value, Buffer.from(vr === 'UI' ? [0] : [0x20])]) : value;
  if (implicitVR && group !== 0x0002) {
    const head = Buffer.alloc(8);
    head.writeUInt16LE(group, 0);
    head.writeUInt16LE(el, 2);
    head.writeUInt32LE(pad.length, 4);
    return Buffer.concat([head, pad]);
  }
  const long = LONG_VR.has(vr);
  const head = Buffer.alloc(long ? 12 : 8);
  head.writeUInt16LE(group, 0);
  head.writeUInt16LE(el, 2);
  head.write(vr, 4, 'latin1');
  if (long) head.writeUInt32LE(pad.length, 8);
  else head.writeUInt16LE(pad.length, 6);
  return Buffer.concat([head, pad]);
}
export const str = (g: number, e: number, vr: string, v: string) =>
  element(g, e, vr, Buffer.from(v, 'latin1'));
export const us = (g: number, e: number, v: number) => {
  const b = Buffer.alloc(2);
  b.writeUInt16LE(v);
  return element(g, e, 'US', b);
};
export const ds = (v: readonly number[]) => v.map((x) => String(+x.toFixed(6))).join('\\');

export function writeDicomSlice(path: string, s: DicomSlice): void {
  const sop = s.sopClass ?? (s.modality === 'CT' ? CT_STORAGE : MR_STORAGE);
  const instanceUid = `1.2.826.0.1.3680043.9.7777.${s.seriesNumber ?? 1}.${s.instance}`;
  const body = [
    str(0x0008, 0x0016, 'UI', sop),
    str(0x0008, 0x0018, 'UI', instanceUid),
    str(0x0008, 0x0060, 'CS', s.modality ?? 'MR'),
    str(0x0008, 0x103e, 'LO', s.seriesDescription ?? 'cine'),
    ...(s.patientName !== undefined ? [str(0x0010, 0x0010, 'PN', s.patientName)] : []),
    ...(s.patientId !== undefined ? [str(0x0010, 0x0020, 'LO', s.patientId)] : []),
    ...(s.sliceThickness !== undefined ? [str(0x0018, 0x0050, 'DS', ds([s.sliceThickness]))] : []),
    ...(s.triggerTimeMs !== undefined ? [str(0x0018, 0x1060, 'DS', ds([s.triggerTimeMs]))] : []),
    ...(s.nominalIntervalMs !== undefined
      ? [str(0x0018, 0x1062, 'IS', String(Math.round(s.nominalIntervalMs)))]
      : []),
    ...(s.heartRateBpm !== undefined ? [str(0x0018, 0x1088, 'IS', String(s.heartRateBpm))] : []),
    str(0x0020, 0x000d, 'UI', STUDY_UID),
    str(0x0020, 0x000e, 'UI', s.seriesUid ?? '1.2.826.0.1.3680043.9.7777.1.1'),
    str(0x0020, 0x0011, 'IS', String(s.seriesNumber ?? 1)),
    str(0x0020, 0x0013, 'IS', String(s.instance)),
    str(0x0020, 0x0032, 'DS', ds(s.position)),
    str(0x0020, 0x0037, 'DS', ds(s.orientation ?? [1, 0, 0, 0, 1, 0])),
    ...(s.frameOfReferenceUid !== undefined
      ? [str(0x0020, 0x0052, 'UI', s.frameOfReferenceUid)]
      : []),
    us(0x0028, 0x0002, 1),
    str(0x0028, 0x0004, 'CS', 'MONOCHROME2'),
    ...(s.frames !== undefined ? [str(0x0028, 0x0008, 'IS', String(s.frames))] : []),
    us(0x0028, 0x0010, s.rows),
    us(0x0028, 0x0011, s.columns),
    str(0x0028, 0x0030, 'DS', ds(s.pixelSpacing ?? [1.5, 1.5])),
    us(0x0028, 0x0100, 16),
    us(0x0028, 0x0101, 16),
    us(0x0028, 0x0102, 15),
    us(0x0028, 0x0103, 0),
    ...(s.rescale
      ? [
          str(0x0028, 0x1052, 'DS', ds([s.rescale.intercept])),
          str(0x0028, 0x1053, 'DS', ds([s.rescale.slope])),
        ]
      : []),
    element(
      0x7fe0,
      0x0010,
      'OW',
      Buffer.from(s.pixels.buffer, s.pixels.byteOffset, s.pixels.byteLength),
    ),
  ];
  writePart10(path, sop, instanceUid, body);
}

// ---- multi-frame files: functional groups as nested sequences ----

export const sortByTag = (els: Buffer[]) =>
  [...els].sort(
    (a, b) => a.readUInt16LE(0) - b.readUInt16LE(0) || a.readUInt16LE(2) - b.readUInt16LE(2),
  );
export const fd = (g: number, e: number, v: readonly number[]) => {
  const b = Buffer.alloc(8 * v.length);
  v.forEach((x, i) => b.writeDoubleLE(x, 8 * i));
  return element(g, e, 'FD', b);
};
export const ul = (g: number, e: number, v: number) => {
  const b = Buffer.alloc(4);
  b.writeUInt32LE(v);
  return element(g, e, 'UL', b);
};
/** A sequence of items; `undefinedLength` writes items and sequence with delimiters, as many scanners do. */
export function seq(g: number, e: number, itemsOf: Buffer[][], undefinedLength = false): Buffer {
  const items = itemsOf.map((els) => {
    const body = Buffer.concat(sortByTag(els));
    const head = Buffer.alloc(8);
    head.writeUInt16LE(0xfffe, 0);
    head.writeUInt16LE(0xe000, 2);
    head.writeUInt32LE(undefinedLength ? 0xffffffff : body.length, 4);
    const end = Buffer.from([0xfe, 0xff, 0x0d, 0xe0, 0, 0, 0, 0]);
    return Buffer.concat(undefinedLength ? [head, body, end] : [head, body]);
  });
  const value = Buffer.concat(items);
  const head = Buffer.alloc(implicitVR ? 8 : 12);
  head.writeUInt16LE(g, 0);
  head.writeUInt16LE(e, 2);
  if (implicitVR) head.writeUInt32LE(undefinedLength ? 0xffffffff : value.length, 4);
  else {
    head.write('SQ', 4, 'latin1');
    head.writeUInt32LE(undefinedLength ? 0xffffffff : value.length, 8);
  }
  const end = Buffer.from([0xfe, 0xff, 0xdd, 0xe0, 0, 0, 0, 0]);
  return Buffer.concat(undefinedLength ? [head, value, end] : [head, value]);
}

export function writePart10(path: string, sop: string, uid: string, body: Buffer[]): void {
  const syntax = implicitVR ? IMPLICIT_LE : EXPLICIT_LE;
  const meta = Buffer.concat([
    element(0x0002, 0x0001, 'OB', Buffer.from([0, 1])),
    str(0x0002, 0x0002, 'UI', sop),
    str(0x0002, 0x0003, 'UI', uid),
    str(0x0002, 0x0010, 'UI', syntax),
    str(0x0002, 0x0012, 'UI', '1.2.826.0.1.3680043.9.7777.0'),
  ]);
  const length = Buffer.alloc(4);
  length.writeUInt32LE(meta.length);
  writeFileSync(
    path,
    Buffer.concat([
      Buffer.alloc(128),
      Buffer.from('DICM', 'latin1'),
      element(0x0002, 0x0000, 'UL', length),
      meta,
      ...sortByTag(body),
    ]),
  );
}

export const pixelTags = (rows: number, columns: number, frames: number, bits: 8 | 16) => [
  us(0x0028, 0x0002, 1),
  str(0x0028, 0x0004, 'CS', 'MONOCHROME2'),
  str(0x0028, 0x0008, 'IS', String(frames)),
  us(0x0028, 0x0010, rows),
  us(0x0028, 0x0011, columns),
  us(0x0028, 0x0100, bits),
  us(0x0028, 0x0101, bits),
  us(0x0028, 0x0102, bits - 1),
  us(0x0028, 0x0103, 0),
];
export const pixelData = (p: Uint8Array | Uint16Array) =>
  element(
    0x7fe0,
    0x0010,
    p instanceof Uint8Array ? 'OB' : 'OW',
    Buffer.from(p.buffer, p.byteOffset, p.byteLength),
  );
