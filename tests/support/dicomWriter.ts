/**
 * A small DICOM Part 10 writer for the importer's tests: Explicit VR Little Endian, one 16-bit
 * monochrome frame, the geometry and timing tags the importer reads (and the SOP class and frame
 * count a multi-frame file carries). No patient tags. Real files for the real reader
 * (@itk-wasm/dicom's GDCM), written the way a scanner's are.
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
  instance: number;
  seriesUid?: string;
  seriesNumber?: number;
  seriesDescription?: string;
  sopClass?: string;
  frames?: number;
  pixels: Uint16Array;
}

const MR_STORAGE = '1.2.840.10008.5.1.4.1.1.4';
const EXPLICIT_LE = '1.2.840.10008.1.2.1';
const IMPLICIT_LE = '1.2.840.10008.1.2';
const LONG_VR = new Set(['OB', 'OW', 'OF', 'SQ', 'UT', 'UN']);

/** Set while a data set is written implicit VR little endian (tag, 4-byte length, value). */
let implicitVR = false;

function element(group: number, el: number, vr: string, value: Buffer): Buffer {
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
const str = (g: number, e: number, vr: string, v: string) =>
  element(g, e, vr, Buffer.from(v, 'latin1'));
const us = (g: number, e: number, v: number) => {
  const b = Buffer.alloc(2);
  b.writeUInt16LE(v);
  return element(g, e, 'US', b);
};
const ds = (v: readonly number[]) => v.map((x) => String(+x.toFixed(6))).join('\\');

export function writeDicomSlice(path: string, s: DicomSlice): void {
  const sop = s.sopClass ?? MR_STORAGE;
  const instanceUid = `1.2.826.0.1.3680043.9.7777.${s.seriesNumber ?? 1}.${s.instance}`;
  const body = [
    str(0x0008, 0x0016, 'UI', sop),
    str(0x0008, 0x0018, 'UI', instanceUid),
    str(0x0008, 0x0060, 'CS', 'MR'),
    str(0x0008, 0x103e, 'LO', s.seriesDescription ?? 'cine'),
    ...(s.sliceThickness !== undefined ? [str(0x0018, 0x0050, 'DS', ds([s.sliceThickness]))] : []),
    ...(s.triggerTimeMs !== undefined ? [str(0x0018, 0x1060, 'DS', ds([s.triggerTimeMs]))] : []),
    ...(s.heartRateBpm !== undefined ? [str(0x0018, 0x1088, 'IS', String(s.heartRateBpm))] : []),
    str(0x0020, 0x000d, 'UI', '1.2.826.0.1.3680043.9.7777.1'),
    str(0x0020, 0x000e, 'UI', s.seriesUid ?? '1.2.826.0.1.3680043.9.7777.1.1'),
    str(0x0020, 0x0011, 'IS', String(s.seriesNumber ?? 1)),
    str(0x0020, 0x0013, 'IS', String(s.instance)),
    str(0x0020, 0x0032, 'DS', ds(s.position)),
    str(0x0020, 0x0037, 'DS', ds(s.orientation ?? [1, 0, 0, 0, 1, 0])),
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
    element(
      0x7fe0,
      0x0010,
      'OW',
      Buffer.from(s.pixels.buffer, s.pixels.byteOffset, s.pixels.byteLength),
    ),
  ];
  const meta = [
    element(0x0002, 0x0001, 'OB', Buffer.from([0, 1])),
    str(0x0002, 0x0002, 'UI', sop),
    str(0x0002, 0x0003, 'UI', instanceUid),
    str(0x0002, 0x0010, 'UI', EXPLICIT_LE),
    str(0x0002, 0x0012, 'UI', '1.2.826.0.1.3680043.9.7777.0'),
  ];
  const metaBytes = Buffer.concat(meta);
  const length = Buffer.alloc(4);
  length.writeUInt32LE(metaBytes.length);
  writeFileSync(
    path,
    Buffer.concat([
      Buffer.alloc(128),
      Buffer.from('DICM', 'latin1'),
      element(0x0002, 0x0000, 'UL', length),
      metaBytes,
      ...body,
    ]),
  );
}

// ---- multi-frame files: functional groups as nested sequences ----

const sortByTag = (els: Buffer[]) =>
  [...els].sort(
    (a, b) => a.readUInt16LE(0) - b.readUInt16LE(0) || a.readUInt16LE(2) - b.readUInt16LE(2),
  );
const fd = (g: number, e: number, v: readonly number[]) => {
  const b = Buffer.alloc(8 * v.length);
  v.forEach((x, i) => b.writeDoubleLE(x, 8 * i));
  return element(g, e, 'FD', b);
};
const ul = (g: number, e: number, v: number) => {
  const b = Buffer.alloc(4);
  b.writeUInt32LE(v);
  return element(g, e, 'UL', b);
};
/** A sequence of items; `undefinedLength` writes items and sequence with delimiters, as many scanners do. */
function seq(g: number, e: number, itemsOf: Buffer[][], undefinedLength = false): Buffer {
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

function writePart10(path: string, sop: string, uid: string, body: Buffer[]): void {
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

const pixelTags = (rows: number, columns: number, frames: number, bits: 8 | 16) => [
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
const pixelData = (p: Uint8Array | Uint16Array) =>
  element(
    0x7fe0,
    0x0010,
    p instanceof Uint8Array ? 'OB' : 'OW',
    Buffer.from(p.buffer, p.byteOffset, p.byteLength),
  );

export interface EnhancedFrame {
  position: [number, number, number];
  triggerMs?: number;
  temporalIndex?: number;
}

/**
 * An Enhanced MR Image Storage file: every frame's Plane Position and Frame Content (and cardiac
 * trigger delay) per frame, orientation and pixel measures shared — as scanners write a cine.
 */
export function writeEnhancedMr(
  path: string,
  o: {
    rows: number;
    columns: number;
    frames: EnhancedFrame[];
    orientation?: [number, number, number, number, number, number];
    pixelSpacing?: [number, number];
    sliceThickness?: number;
    heartRateBpm?: number;
    seriesNumber?: number;
    /** Per-frame rescale (Pixel Value Transformation): slope and intercept. */
    rescale?: [number, number];
    /** Written implicit VR little endian (sequences of defined and undefined length alike). */
    implicit?: boolean;
    pixels: Uint16Array;
  },
): void {
  implicitVR = !!o.implicit;
  try {
    enhancedMr(path, o);
  } finally {
    implicitVR = false;
  }
}

function enhancedMr(path: string, o: Parameters<typeof writeEnhancedMr>[1]): void {
  const sop = '1.2.840.10008.5.1.4.1.1.4.1';
  const uid = `1.2.826.0.1.3680043.9.7777.${o.seriesNumber ?? 1}.9`;
  const shared = [
    seq(0x0020, 0x9116, [[str(0x0020, 0x0037, 'DS', ds(o.orientation ?? [1, 0, 0, 0, 1, 0]))]]),
    seq(0x0028, 0x9110, [
      [
        str(0x0028, 0x0030, 'DS', ds(o.pixelSpacing ?? [1.5, 1.5])),
        str(0x0018, 0x0050, 'DS', ds([o.sliceThickness ?? 6])),
      ],
    ]),
    ...(o.rescale
      ? [
          seq(0x0028, 0x9145, [
            [
              str(0x0028, 0x1052, 'DS', ds([o.rescale[1]])),
              str(0x0028, 0x1053, 'DS', ds([o.rescale[0]])),
            ],
          ]),
        ]
      : []),
  ];
  const perFrame = o.frames.map((f) => [
    seq(0x0020, 0x9113, [[str(0x0020, 0x0032, 'DS', ds(f.position))]], true),
    seq(0x0020, 0x9111, [[ul(0x0020, 0x9128, f.temporalIndex ?? 1)]], true),
    ...(f.triggerMs !== undefined
      ? [seq(0x0018, 0x9118, [[fd(0x0020, 0x9153, [f.triggerMs])]], true)]
      : []),
  ]);
  writePart10(path, sop, uid, [
    str(0x0008, 0x0016, 'UI', sop),
    str(0x0008, 0x0018, 'UI', uid),
    str(0x0008, 0x0060, 'CS', 'MR'),
    str(0x0008, 0x103e, 'LO', 'enhanced cine'),
    ...(o.heartRateBpm !== undefined ? [str(0x0018, 0x1088, 'IS', String(o.heartRateBpm))] : []),
    str(0x0020, 0x000d, 'UI', '1.2.826.0.1.3680043.9.7777.1'),
    str(0x0020, 0x000e, 'UI', `1.2.826.0.1.3680043.9.7777.1.${o.seriesNumber ?? 1}`),
    str(0x0020, 0x0011, 'IS', String(o.seriesNumber ?? 1)),
    str(0x0020, 0x0013, 'IS', '1'),
    ...pixelTags(o.rows, o.columns, o.frames.length, 16),
    seq(0x5200, 0x9229, [shared]),
    seq(0x5200, 0x9230, perFrame, true),
    pixelData(o.pixels),
  ]);
}

/**
 * An Enhanced US Volume Storage file: `volumes` × `slices` frames of 8-bit pixels on the grid
 * `voxelToWorld` (row-major 4×4, orthogonal), each frame's Plane Position (Volume), Frame Content
 * and Temporal Position (its volume's time offset) per frame, Plane Orientation (Volume) and
 * Pixel Measures (with SpacingBetweenSlices) shared.
 */
export function writeEnhancedUs(
  path: string,
  o: {
    dims: [number, number, number];
    voxelToWorld: number[];
    volumes: number;
    frameTimeMs: number;
    heartRateBpm?: number;
    /** Volume after volume, each plane after plane. */
    pixels: Uint8Array;
  },
): void {
  const sop = '1.2.840.10008.5.1.4.1.1.6.2';
  const uid = '1.2.826.0.1.3680043.9.7777.3.1';
  const m = o.voxelToWorld;
  const col = (i: number) => [m[i]!, m[4 + i]!, m[8 + i]!];
  const norm = (v: number[]) => Math.hypot(...v);
  const [sx, sy, sz] = [norm(col(0)), norm(col(1)), norm(col(2))];
  const perFrame: Buffer[][] = [];
  for (let v = 0; v < o.volumes; v++)
    for (let z = 0; z < o.dims[2]; z++)
      perFrame.push([
        seq(0x0020, 0x930e, [
          [
            fd(
              0x0020,
              0x9301,
              [0, 1, 2].map((r) => m[4 * r + 3]! + z * m[4 * r + 2]!),
            ),
          ],
        ]),
        seq(0x0020, 0x9111, [[ul(0x0020, 0x9128, v + 1), ul(0x0020, 0x9057, z + 1)]]),
        seq(0x0020, 0x9310, [[fd(0x0020, 0x930d, [(v * o.frameTimeMs) / 1000])]]),
      ]);
  writePart10(path, sop, uid, [
    str(0x0008, 0x0016, 'UI', sop),
    str(0x0008, 0x0018, 'UI', uid),
    str(0x0008, 0x0060, 'CS', 'US'),
    ...(o.heartRateBpm !== undefined ? [str(0x0018, 0x1088, 'IS', String(o.heartRateBpm))] : []),
    str(0x0020, 0x000d, 'UI', '1.2.826.0.1.3680043.9.7777.1'),
    str(0x0020, 0x000e, 'UI', '1.2.826.0.1.3680043.9.7777.3'),
    str(0x0020, 0x0011, 'IS', '3'),
    ...pixelTags(o.dims[1], o.dims[0], o.volumes * o.dims[2], 8),
    seq(0x5200, 0x9229, [
      [
        seq(0x0020, 0x930f, [
          [fd(0x0020, 0x9302, [...col(0).map((x) => x / sx), ...col(1).map((x) => x / sy)])],
        ]),
        seq(0x0028, 0x9110, [
          [str(0x0028, 0x0030, 'DS', ds([sy, sx])), str(0x0018, 0x0088, 'DS', ds([sz]))],
        ]),
      ],
    ]),
    seq(0x5200, 0x9230, perFrame),
    pixelData(o.pixels),
  ]);
}

/**
 * A Philips QLAB Cartesian export as SlicerHeart reads it: its own SOP class, NumberOfFrames
 * = volumes, the slice count (3001,1001) and slice spacing in cm (3001,1003) in a private group,
 * PhysicalDeltaX/Y in cm, FrameTime, 8-bit voxels volume after volume.
 */
export function writePhilipsCartesian(
  path: string,
  o: {
    rows: number;
    columns: number;
    slices: number;
    volumes: number;
    spacingMm: [number, number, number];
    frameTimeMs: number;
    pixels: Uint8Array;
  },
): void {
  const sop = '1.2.840.113543.6.6.1.3.10002';
  const uid = '1.2.826.0.1.3680043.9.7777.4.1';
  writePart10(path, sop, uid, [
    str(0x0008, 0x0016, 'UI', sop),
    str(0x0008, 0x0018, 'UI', uid),
    str(0x0008, 0x0060, 'CS', 'US'),
    str(0x0008, 0x0070, 'LO', 'Philips Medical Systems'),
    str(0x0018, 0x1063, 'DS', ds([o.frameTimeMs])),
    us(0x0018, 0x6024, 3),
    us(0x0018, 0x6026, 3),
    fd(0x0018, 0x602c, [o.spacingMm[0] / 10]),
    fd(0x0018, 0x602e, [o.spacingMm[1] / 10]),
    ...pixelTags(o.rows, o.columns, o.volumes, 8),
    str(0x3001, 0x0010, 'LO', 'Philips3D'),
    ul(0x3001, 0x1001, o.slices),
    fd(0x3001, 0x1003, [o.spacingMm[2] / 10]),
    pixelData(o.pixels),
  ]);
}

/**
 * An ultrasound file as a scanner stores it natively or as a 2D loop: the SOP class, the
 * manufacturer and, where given, a private group's creator (GE's 7FE1, Philips's 200D).
 */
export function writeUltrasoundOther(
  path: string,
  o: { sopClass: string; manufacturer: string; creator?: [number, string]; frames?: number },
): void {
  const uid = '1.2.826.0.1.3680043.9.7777.5.1';
  const frames = o.frames ?? 2;
  writePart10(path, o.sopClass, uid, [
    str(0x0008, 0x0016, 'UI', o.sopClass),
    str(0x0008, 0x0018, 'UI', uid),
    str(0x0008, 0x0060, 'CS', 'US'),
    str(0x0008, 0x0070, 'LO', o.manufacturer),
    ...(o.creator ? [str(o.creator[0], 0x0010, 'LO', o.creator[1])] : []),
    ...pixelTags(4, 4, frames, 8),
    pixelData(new Uint8Array(16 * frames)),
  ]);
}
