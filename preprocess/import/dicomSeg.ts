/**
 * A DICOM Segmentation (Segmentation Storage) read as the importer reads an Enhanced MR
 * (issue 32, part 5): the header by dicomParse.ts (truncation, runaway nesting and lengths past
 * the file refused there), each frame's plane and timing by dicomFrames.ts, and what a SEG adds:
 * its segments and their Segmented Property Type codes, each frame's Referenced Segment Number
 * and Dimension Index Values (with the dimensions' pointers), and the pixels — BINARY (1 bit a
 * pixel, LSB first, frames back to back, as PS3.5 8.1.1 packs them) or FRACTIONAL (8 bits, up
 * to Maximum Fractional Value) — as u8 masks 0–255, the package's soft-mask scale.
 *
 * Everything a reader could misread is refused whole here, naming the file: not DICOM, not a
 * SEG, a segmentation type or bit depth that is not BINARY/1 or FRACTIONAL/8, compressed pixels,
 * pixel data shorter than its frames, a frame without its plane or naming no segment. Where the
 * frames go on the MR grid is segLabels.ts's. Portable, no patient tag is read.
 */
import {
  frameGroups,
  items,
  num,
  nums,
  readDicomHeader,
  str,
  tag,
  type DicomHeader,
} from './dicomParse.ts';
import { frameInfos, T, type FrameInfo } from './dicomFrames.ts';
import { segmentChannel, type MaskChannelId } from './dicomCodes.ts';
import type { ImportFile } from './io.ts';
import { ImportError } from './volume.ts';

export const SEGMENTATION_STORAGE = '1.2.840.10008.5.1.4.1.1.66.4';

const S = {
  studyUid: tag(0x0020, 0x000d),
  frameOfReference: tag(0x0020, 0x0052),
  segmentationType: tag(0x0062, 0x0001),
  segments: tag(0x0062, 0x0002),
  segmentNumber: tag(0x0062, 0x0004),
  segmentLabel: tag(0x0062, 0x0005),
  propertyType: tag(0x0062, 0x000f),
  segmentIdentification: tag(0x0062, 0x000a),
  referencedSegment: tag(0x0062, 0x000b),
  maxFractional: tag(0x0062, 0x000e),
  codeValue: tag(0x0008, 0x0100),
  codingScheme: tag(0x0008, 0x0102),
  codeMeaning: tag(0x0008, 0x0104),
  dimensionIndex: tag(0x0020, 0x9222),
  dimensionPointer: tag(0x0020, 0x9165),
  dimensionValues: tag(0x0020, 0x9157),
};

export interface SegSegment {
  number: number;
  label: string;
  /** Its Segmented Property Type (value, scheme, meaning). */
  type: { value: string; scheme: string; meaning: string };
  /** The package's mask it fills, or null (a structure no mask holds). */
  channel: MaskChannelId | null;
}

export interface SegFrame extends FrameInfo {
  segment: number;
  /** Dimension Index Values, in the order of `Segmentation.dimensions`. */
  dimensionValues: number[];
}

export interface Segmentation {
  name: string;
  type: 'BINARY' | 'FRACTIONAL';
  studyInstanceUid: string | undefined;
  frameOfReferenceUid: string | undefined;
  rows: number;
  columns: number;
  segments: SegSegment[];
  frames: SegFrame[];
  /** Each dimension's index pointer (the attribute its values index), as a tag number. */
  dimensions: number[];
  /** Every frame's pixels as a u8 mask (BINARY: 0 or 255; FRACTIONAL: scaled to 255). */
  readFrames(): Promise<(frame: number) => Uint8Array>;
}

/** An Attribute Tag (AT) element's values: pairs of little-endian u16 (group, element). */
function attributeTags(ds: Map<number, { value: Uint8Array }> | undefined, t: number): number[] {
  const v = ds?.get(t)?.value;
  if (!v) return [];
  const view = new DataView(v.buffer, v.byteOffset, v.byteLength);
  return Array.from({ length: v.length >> 2 }, (_, i) =>
    tag(view.getUint16(i * 4, true), view.getUint16(i * 4 + 2, true)),
  );
}

function segmentsOf(h: DicomHeader, fail: (p: string) => never): SegSegment[] {
  const list = items(h.dataset, S.segments).map((s) => {
    const code = items(s, S.propertyType)[0];
    const type = {
      value: str(code, S.codeValue) ?? '',
      scheme: str(code, S.codingScheme) ?? '',
      meaning: str(code, S.codeMeaning) ?? '',
    };
    return {
      number: num(s, S.segmentNumber),
      label: str(s, S.segmentLabel) ?? '',
      type,
      channel: segmentChannel(type),
    };
  });
  if (!list.length) fail('it has no segments (Segment Sequence (0062,0002) is empty)');
  for (const s of list)
    if (!Number.isInteger(s.number)) fail(`a segment has no Segment Number (0062,0004)`);
  return list;
}

function framesOf(
  h: DicomHeader,
  name: string,
  segments: SegSegment[],
  fail: (p: string) => never,
) {
  const g = frameGroups(h);
  let infos: FrameInfo[] = [];
  try {
    infos = frameInfos(h, name);
  } catch (e) {
    if (e instanceof ImportError) fail(e.problem);
    throw e;
  }
  return infos.map((f): SegFrame => {
    const segment = num(g.macro(f.index, S.segmentIdentification), S.referencedSegment);
    const at = `frame ${f.index + 1}`;
    if (Number.isNaN(segment)) fail(`${at} names no segment (Referenced Segment Number)`);
    if (!segments.some((s) => s.number === segment))
      fail(`${at} names segment ${segment}, which the Segment Sequence does not hold`);
    if (f.position.length !== 3) fail(`${at} has no Plane Position (Patient) (0020,0032)`);
    if (f.orientation.length !== 6) fail(`${at} has no Plane Orientation (Patient) (0020,0037)`);
    if (f.pixelSpacing.length !== 2) fail(`${at} has no Pixel Spacing (0028,0030)`);
    const dimensionValues = nums(g.macro(f.index, T.frameContent), S.dimensionValues);
    return { ...f, segment, dimensionValues };
  });
}

/** The pixel format: BINARY with 1 bit, or FRACTIONAL with 8 bits and its maximum. */
function pixelFormat(h: DicomHeader, fail: (p: string) => never) {
  const type = str(h.dataset, S.segmentationType) ?? '';
  const bits = num(h.dataset, T.bitsAllocated);
  if (type === 'BINARY') {
    if (bits !== 1) fail(`a BINARY segmentation with BitsAllocated ${bits} (1 expected)`);
    return { type, max: 1 } as const;
  }
  if (type !== 'FRACTIONAL')
    fail(`Segmentation Type "${type || 'missing'}": BINARY and FRACTIONAL are read`);
  const max = num(h.dataset, S.maxFractional);
  if (bits !== 8) fail(`a FRACTIONAL segmentation with BitsAllocated ${bits} (8 expected)`);
  if (!(Number.isInteger(max) && max >= 1 && max <= 255))
    fail(`Maximum Fractional Value (0062,000E) is ${Number.isNaN(max) ? 'missing' : max}`);
  return { type: 'FRACTIONAL', max } as const;
}

/** The header's step is the importer's "read labels", with the file named. */
async function header(file: ImportFile): Promise<DicomHeader> {
  try {
    return await readDicomHeader(file);
  } catch (e) {
    if (e instanceof ImportError) throw new ImportError('read labels', file.name, e.problem);
    throw e;
  }
}

/** The frames' pixels, checked to be all there, read when called. */
function pixelReader(
  file: ImportFile,
  h: DicomHeader,
  format: ReturnType<typeof pixelFormat>,
  frames: number,
  per: number,
  fail: (p: string) => never,
): Segmentation['readFrames'] {
  if (!h.pixels) fail('it has no pixel data (7FE0,0010)');
  const { offset, length, encapsulated } = h.pixels!;
  if (encapsulated)
    fail(
      `its pixel data is compressed (${h.transferSyntax}): re-save it uncompressed (dcmtk: dcmconv +te)`,
    );
  const need = format.type === 'BINARY' ? Math.ceil((frames * per) / 8) : frames * per;
  if (length < need) fail(`its pixel data holds ${length} bytes, not ${need} for ${frames} frames`);
  return async () => {
    const bytes = new Uint8Array(await file.blob.slice(offset, offset + need).arrayBuffer());
    if (bytes.length < need) fail('the file ends inside its pixel data (truncated)');
    return format.type === 'BINARY'
      ? (i) => unpackBits(bytes, i * per, per)
      : (i) => scaleFractional(bytes.subarray(i * per, (i + 1) * per), format.max);
  };
}

/** Read a SEG's header and frames; its pixels when `readFrames` is called. */
export async function readSegmentation(file: ImportFile): Promise<Segmentation> {
  const fail = (p: string): never => {
    throw new ImportError('read labels', file.name, p);
  };
  const h = await header(file);
  const sop = str(h.dataset, T.sopClass) ?? '';
  if (sop !== SEGMENTATION_STORAGE)
    fail(
      `not a DICOM Segmentation: its SOP class is ${sop || 'missing'} (${str(h.dataset, T.modality) || 'no modality'}), a SEG's is ${SEGMENTATION_STORAGE}`,
    );
  const format = pixelFormat(h, fail);
  const [rows, columns] = [num(h.dataset, T.rows), num(h.dataset, T.columns)];
  if (!(rows > 0 && columns > 0)) fail('Rows/Columns (0028,0010/0011) missing');
  const segments = segmentsOf(h, fail);
  const frames = framesOf(h, file.name, segments, fail);
  return {
    name: file.name,
    type: format.type,
    studyInstanceUid: str(h.dataset, S.studyUid),
    frameOfReferenceUid: str(h.dataset, S.frameOfReference),
    rows,
    columns,
    segments,
    frames,
    dimensions: items(h.dataset, S.dimensionIndex).map(
      (d) => attributeTags(d, S.dimensionPointer)[0] ?? 0,
    ),
    readFrames: pixelReader(file, h, format, frames.length, rows * columns, fail),
  };
}

/** `count` 1-bit pixels from bit `from` (LSB first) as 0/255. */
export function unpackBits(bits: Uint8Array, from: number, count: number): Uint8Array {
  const out = new Uint8Array(count);
  for (let v = 0; v < count; v++) {
    const b = from + v;
    if ((bits[b >> 3]! >> (b & 7)) & 1) out[v] = 255;
  }
  return out;
}

/** Fractional values 0…max as 0–255 (max 255: as they are). */
function scaleFractional(values: Uint8Array, max: number): Uint8Array {
  if (max === 255) return values.slice();
  return values.map((v) => Math.round((Math.min(v, max) * 255) / max));
}
