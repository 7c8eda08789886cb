/**
 * Our own reader of a DICOM file's data set, for what GDCM's tag reader (through
 * @itk-wasm/dicom) does not give: the nested sequences of multi-frame files — the shared and
 * per-frame functional groups that hold an Enhanced MR's or a 3D ultrasound volume's geometry and
 * timing — and where the pixel data starts, so one frame is read without the others.
 *
 * Part 10 files (128-byte preamble, "DICM", the meta group in explicit little endian), the same
 * without the preamble, and bare data sets (implicit little endian, or explicit); explicit and implicit little endian and the encapsulated
 * (compressed) syntaxes, whose pixels are left to GDCM. Big endian (retired) and deflated data
 * sets are refused, with how to re-save them. Only the header is read: the file is read in growing pieces until the pixel data's
 * element, whose value is located, not read. Lengths past the file, nesting past 8 levels and
 * over 2 million elements are refused by name. Nothing here reads a patient tag's value.
 */
import { head, type ImportFile } from './io.ts';
import { ImportError } from './volume.ts';

export const tag = (group: number, element: number) => ((group << 16) | element) >>> 0;
const PIXEL_DATA = tag(0x7fe0, 0x0010);
const ITEM = tag(0xfffe, 0xe000);
const ITEM_END = tag(0xfffe, 0xe00d);
const SEQ_END = tag(0xfffe, 0xe0dd);
const UNDEFINED = 0xffffffff;

export const TS = {
  implicitLE: '1.2.840.10008.1.2',
  explicitLE: '1.2.840.10008.1.2.1',
  deflatedLE: '1.2.840.10008.1.2.1.99',
  explicitBE: '1.2.840.10008.1.2.2',
};

export interface DicomElement {
  vr: string;
  /** The value's bytes (empty for a sequence). */
  value: Uint8Array;
  items?: DicomDataset[];
}
export type DicomDataset = Map<number, DicomElement>;

export interface DicomHeader {
  transferSyntax: string;
  dataset: DicomDataset;
  /** Where the pixel data's value lies in the file, and whether it is encapsulated (compressed). */
  pixels: { offset: number; length: number; encapsulated: boolean } | null;
}

/** Value representations where an implicit-VR file needs them (the binary and sequence tags read). */
const IMPLICIT_VR: Record<number, string> = {
  [tag(0x0028, 0x0002)]: 'US',
  [tag(0x0028, 0x0006)]: 'US',
  [tag(0x0028, 0x0010)]: 'US',
  [tag(0x0028, 0x0011)]: 'US',
  [tag(0x0028, 0x0100)]: 'US',
  [tag(0x0028, 0x0101)]: 'US',
  [tag(0x0028, 0x0102)]: 'US',
  [tag(0x0028, 0x0103)]: 'US',
  [tag(0x0018, 0x6024)]: 'US',
  [tag(0x0018, 0x6026)]: 'US',
  [tag(0x0018, 0x602c)]: 'FD',
  [tag(0x0018, 0x602e)]: 'FD',
  [tag(0x0020, 0x9128)]: 'UL',
  [tag(0x0020, 0x9057)]: 'UL',
  [tag(0x0020, 0x9157)]: 'UL',
  [tag(0x0020, 0x9153)]: 'FD',
  [tag(0x0020, 0x9301)]: 'FD',
  [tag(0x0020, 0x9302)]: 'FD',
  [tag(0x0020, 0x930d)]: 'FD',
  // The functional-group sequences (defined-length ones are not recognisable by their length)
  [tag(0x5200, 0x9229)]: 'SQ',
  [tag(0x5200, 0x9230)]: 'SQ',
  [tag(0x0020, 0x9111)]: 'SQ',
  [tag(0x0020, 0x9113)]: 'SQ',
  [tag(0x0020, 0x9116)]: 'SQ',
  [tag(0x0020, 0x930e)]: 'SQ',
  [tag(0x0020, 0x930f)]: 'SQ',
  [tag(0x0020, 0x9310)]: 'SQ',
  [tag(0x0028, 0x9110)]: 'SQ',
  [tag(0x0028, 0x9145)]: 'SQ',
  [tag(0x0018, 0x9118)]: 'SQ',
  // A Segmentation's (dicomSeg.ts): its segments, their codes, each frame's segment
  [tag(0x0062, 0x0002)]: 'SQ',
  [tag(0x0062, 0x0003)]: 'SQ',
  [tag(0x0062, 0x000f)]: 'SQ',
  [tag(0x0062, 0x000a)]: 'SQ',
  [tag(0x0020, 0x9222)]: 'SQ',
  [tag(0x0062, 0x0004)]: 'US',
  [tag(0x0062, 0x000b)]: 'US',
  [tag(0x0062, 0x000e)]: 'US',
};
const BINARY: Record<string, [number, (d: DataView, o: number) => number]> = {
  US: [2, (d, o) => d.getUint16(o, true)],
  SS: [2, (d, o) => d.getInt16(o, true)],
  UL: [4, (d, o) => d.getUint32(o, true)],
  SL: [4, (d, o) => d.getInt32(o, true)],
  FL: [4, (d, o) => d.getFloat32(o, true)],
  FD: [8, (d, o) => d.getFloat64(o, true)],
};
const LONG_VR = new Set([
  'OB',
  'OD',
  'OF',
  'OL',
  'OV',
  'OW',
  'SQ',
  'UC',
  'UN',
  'UR',
  'UT',
  'SV',
  'UV',
]);
const MAX_DEPTH = 8;
const MAX_ELEMENTS = 2_000_000;

class NeedMore extends Error {}

/** Whether a file begins as a DICOM Part 10 file does ("DICM" after the 128-byte preamble). */
export async function isPart10(file: ImportFile): Promise<boolean> {
  return dataSetStart(await head(file, 132)) === 'part10';
}

export const NOT_DICOM =
  'not a DICOM file (no "DICM" after the preamble, and no data set at the start)';

/** Every VR of the standard (PS3.5 6.2): an explicit-VR element carries one at bytes 4–5. */
const VRS = new Set(
  'AE AS AT CS DA DS DT FD FL IS LO LT OB OD OF OL OV OW PN SH SL SQ SS ST SV TM UC UI UL UN UR US UT UV'.split(
    ' ',
  ),
);
const explicitVrAt = (b: Uint8Array, at: number) =>
  b.length >= at + 8 && VRS.has(String.fromCharCode(b[at + 4]!, b[at + 5]!));

/**
 * How a file's data set begins: after the Part 10 preamble; with the meta group but no preamble
 * (some exporters and old archives drop the 128 bytes and "DICM"); a bare data set (group 0008
 * first, implicit little endian as the standard's default, or explicit as some writers leave
 * it); or null — not DICOM.
 */
function dataSetStart(b: Uint8Array): 'part10' | 'meta' | 'bare' | null {
  if (b.length >= 132 && String.fromCharCode(...b.subarray(128, 132)) === 'DICM') return 'part10';
  if (b.length < 8) return null;
  const group = b[0]! | (b[1]! << 8);
  if (group === 0x0002 && explicitVrAt(b, 0)) return 'meta';
  return group === 0x0008 ? 'bare' : null;
}

/**
 * Whether a file may be DICOM at all (a preamble, or a data set at its start): only such files
 * are worth a GDCM call when our reader cannot read them (a stray README is not).
 */
export async function looksLikeDicom(file: ImportFile): Promise<boolean> {
  return dataSetStart(await head(file, 132)) !== null;
}

/**
 * Each file's header, read once: the importer asks for it when it lists a folder's series and
 * again when it reads the pixels, and a DICOMweb retrieve reads it as the instance arrives (so
 * the listing finds it parsed while the network was the wait). By the file's bytes (its Blob:
 * the retrieve names an instance by its SOP only after reading it), held only as long as they are.
 */
const headers = new WeakMap<Blob, Promise<DicomHeader>>();

/** The data set up to the pixel data (located, not read). */
export function readDicomHeader(
  file: ImportFile,
  maxHeaderBytes = 256 << 20,
): Promise<DicomHeader> {
  if (maxHeaderBytes !== 256 << 20) return readHeader(file, maxHeaderBytes);
  let h = headers.get(file.blob);
  if (!h) headers.set(file.blob, (h = readHeader(file, maxHeaderBytes)));
  return h;
}

async function readHeader(file: ImportFile, maxHeaderBytes: number): Promise<DicomHeader> {
  const size = file.blob.size;
  for (let n = Math.min(size, 1 << 20); ; n = Math.min(size, n * 4)) {
    const bytes = await head(file, n);
    try {
      return parse(bytes, size, file.name);
    } catch (e) {
      if (!(e instanceof NeedMore)) throw e;
      if (n >= size)
        throw new ImportError(
          'read DICOM',
          file.name,
          'the file ends inside an element (truncated)',
        );
      if (n >= maxHeaderBytes)
        throw new ImportError(
          'read DICOM',
          file.name,
          `its header is over ${maxHeaderBytes >> 20} MB`,
        );
    }
  }
}

function parse(all: Uint8Array, fileSize: number, name: string): DicomHeader {
  const fail = (p: string): never => {
    throw new ImportError('read DICOM', name, p);
  };
  let offset = 0;
  let transferSyntax = TS.implicitLE;
  const bytes = all;
  const start = dataSetStart(all);
  if (start === null) fail(NOT_DICOM);
  if (start !== 'bare') {
    offset = start === 'part10' ? 132 : 0;
    const meta = new Map<number, DicomElement>();
    const r = reader(all, fileSize, true, fail);
    while (offset + 6 <= all.length && r.view.getUint16(offset, true) === 0x0002) {
      const e = r.element(offset, 0);
      meta.set(e.tag, e.el);
      offset = e.next;
    }
    if (offset + 6 > all.length && all.length < fileSize) throw new NeedMore();
    const ts = meta.get(tag(0x0002, 0x0010));
    transferSyntax = ts
      ? text(ts.value)
      : fail('the meta group has no TransferSyntaxUID (0002,0010)');
  } else if (explicitVrAt(all, 0)) transferSyntax = TS.explicitLE;
  if (transferSyntax === TS.explicitBE)
    fail(
      'explicit big endian (a retired transfer syntax): re-save it little endian (dcmtk: dcmconv +te)',
    );
  if (transferSyntax === TS.deflatedLE)
    fail(
      'the deflated transfer syntax (1.2.840.10008.1.2.1.99) is not read: re-save it uncompressed (dcmtk: dcmconv +te)',
    );
  const explicit = transferSyntax !== TS.implicitLE;
  const r = reader(bytes, fileSize, explicit, fail);
  const dataset: DicomDataset = new Map();
  let pixels: DicomHeader['pixels'] = null;
  while (offset < bytes.length) {
    if (offset + 8 > bytes.length) {
      if (bytes.length < fileSize) throw new NeedMore();
      break;
    }
    const t = tagAt(r.view, offset);
    if (t === PIXEL_DATA) {
      const h = r.elementHead(offset);
      const encapsulated = h.length === UNDEFINED;
      pixels = {
        offset: h.valueAt,
        length: encapsulated ? fileSize - h.valueAt : h.length,
        encapsulated,
      };
      if (!encapsulated && h.valueAt + h.length > fileSize)
        fail(`its pixel data (${h.length} bytes) runs past the end of the file (truncated)`);
      break;
    }
    const e = r.element(offset, 0);
    dataset.set(e.tag, e.el);
    offset = e.next;
  }
  return { transferSyntax, dataset, pixels };
}

function reader(bytes: Uint8Array, total: number, explicit: boolean, fail: (p: string) => never) {
  const view = new DataView(bytes.buffer, bytes.byteOffset, bytes.byteLength);
  let count = 0;
  const need = (end: number) => {
    if (end > bytes.length) {
      if (bytes.length < total) throw new NeedMore();
      fail('the file ends inside an element (truncated)');
    }
  };
  const elementHead = (at: number) => {
    need(at + 8);
    const t = tagAt(view, at);
    const group = t >>> 16;
    // Items and delimiters have no VR in any syntax; the meta group is always explicit.
    if (explicit && group !== 0xfffe) {
      const vr = String.fromCharCode(bytes[at + 4]!, bytes[at + 5]!);
      if (!/^[A-Z]{2}$/.test(vr)) fail(`a malformed element at byte ${at} (VR "${vr}")`);
      if (LONG_VR.has(vr)) {
        need(at + 12);
        return { t, vr, length: view.getUint32(at + 8, true), valueAt: at + 12 };
      }
      return { t, vr, length: view.getUint16(at + 6, true), valueAt: at + 8 };
    }
    const length = view.getUint32(at + 4, true);
    const vr = group === 0xfffe ? '' : (IMPLICIT_VR[t] ?? (length === UNDEFINED ? 'SQ' : 'UN'));
    return { t, vr, length, valueAt: at + 8 };
  };
  const element = (at: number, depth: number): { tag: number; el: DicomElement; next: number } => {
    if (++count > MAX_ELEMENTS) fail(`over ${MAX_ELEMENTS} elements`);
    const h = elementHead(at);
    if (h.vr === 'SQ' || (h.vr === 'UN' && h.length === UNDEFINED)) {
      const { items, next } = sequence(h.valueAt, h.length, depth + 1);
      return { tag: h.t, el: { vr: 'SQ', value: new Uint8Array(0), items }, next };
    }
    if (h.length === UNDEFINED)
      fail(`element ${hex(h.t)} has an undefined length outside a sequence`);
    if (h.valueAt + h.length > total) fail(`element ${hex(h.t)} runs past the end of the file`);
    need(h.valueAt + h.length);
    return {
      tag: h.t,
      el: { vr: h.vr, value: bytes.subarray(h.valueAt, h.valueAt + h.length) },
      next: h.valueAt + h.length,
    };
  };
  const sequence = (at: number, length: number, depth: number) => {
    if (depth > MAX_DEPTH) fail(`sequences nested over ${MAX_DEPTH} deep`);
    const end = length === UNDEFINED ? Infinity : at + length;
    if (end !== Infinity && end > total) fail('a sequence runs past the end of the file');
    const items: DicomDataset[] = [];
    let o = at;
    while (o < end) {
      const h = elementHead(o);
      if (h.t === SEQ_END) return { items, next: h.valueAt };
      if (h.t !== ITEM) fail(`a sequence holds ${hex(h.t)} where an item was expected`);
      const item: DicomDataset = new Map();
      const itemEnd = h.length === UNDEFINED ? Infinity : h.valueAt + h.length;
      o = h.valueAt;
      while (o < itemEnd) {
        need(o + 8);
        if (tagAt(view, o) === ITEM_END) {
          o += 8;
          break;
        }
        const e = element(o, depth);
        item.set(e.tag, e.el);
        o = e.next;
      }
      items.push(item);
    }
    return { items, next: o };
  };
  return { view, element, elementHead };
}

const tagAt = (v: DataView, at: number) => tag(v.getUint16(at, true), v.getUint16(at + 2, true));
const hex = (t: number) =>
  `(${(t >>> 16).toString(16).padStart(4, '0')},${(t & 0xffff).toString(16).padStart(4, '0')})`;
const text = (b: Uint8Array) =>
  String.fromCharCode(...b.subarray(0, 1024))
    .replace(/[\0 ]+$/, '')
    .trim();

// ---- values ----

/** A string element's value (trailing padding removed); undefined when absent. */
export function str(ds: DicomDataset | undefined, t: number): string | undefined {
  const e = ds?.get(t);
  return e && !e.items ? text(e.value) : undefined;
}

/** A numeric element's values: DS/IS strings split at "\", or the binary VRs read. */
export function nums(ds: DicomDataset | undefined, t: number): number[] {
  const e = ds?.get(t);
  if (!e || e.items) return [];
  const bin = BINARY[e.vr];
  if (bin) {
    const [size, get] = bin;
    const v = new DataView(e.value.buffer, e.value.byteOffset, e.value.byteLength);
    return Array.from({ length: Math.floor(e.value.length / size) }, (_, i) => get(v, i * size));
  }
  const s = text(e.value);
  return s ? s.split('\\').map((x) => Number(x.trim())) : [];
}

export const num = (ds: DicomDataset | undefined, t: number): number => nums(ds, t)[0] ?? NaN;

/** A sequence's items (empty when absent). */
export const items = (ds: DicomDataset | undefined, t: number): DicomDataset[] =>
  ds?.get(t)?.items ?? [];

/**
 * One frame's view of a multi-frame file's functional groups: the per-frame item's macro first,
 * then the shared one (as the standard resolves them). `macro` is the sequence's tag.
 */
export function frameGroups(h: DicomHeader) {
  const shared = items(h.dataset, tag(0x5200, 0x9229))[0];
  const perFrame = items(h.dataset, tag(0x5200, 0x9230));
  return {
    perFrameCount: perFrame.length,
    macro(frame: number, macro: number): DicomDataset | undefined {
      return items(perFrame[frame], macro)[0] ?? items(shared, macro)[0];
    },
  };
}
