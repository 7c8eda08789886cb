/**
 * Multi-frame DICOM for the importer's tests: an Enhanced MR cine with its functional groups,
 * a Philips QLAB Cartesian export (as SlicerHeart reads it) and the vendors' native or 2D
 * ultrasound files the importer must name and refuse, written with the Part 10 writer's
 * elements (dicomWriter.ts), no patient tags; and the Enhanced US Volume, the product's writer.
 */
import {
  ds,
  fd,
  pixelData,
  pixelTags,
  seq,
  str,
  STUDY_UID,
  ul,
  us,
  withImplicitVR,
  writePart10,
} from './dicomWriter.ts';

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
  withImplicitVR(!!o.implicit, () => enhancedMr(path, o));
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
    str(0x0020, 0x000d, 'UI', STUDY_UID),
    str(0x0020, 0x000e, 'UI', `${STUDY_UID}.${o.seriesNumber ?? 1}`),
    str(0x0020, 0x0011, 'IS', String(o.seriesNumber ?? 1)),
    str(0x0020, 0x0013, 'IS', '1'),
    ...pixelTags(o.rows, o.columns, o.frames.length, 16),
    seq(0x5200, 0x9229, [shared]),
    seq(0x5200, 0x9230, perFrame, true),
    pixelData(o.pixels),
  ]);
}

/** The Enhanced US Volume is the product's (preprocess/studyUltrasound.ts, `npm run pacs:demo`). */
export { writeEnhancedUs } from '../../preprocess/studyUltrasound.ts';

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
 * manufacturer and, where given, a private group's creator (GE's 7FE1, Philips's 200D) and the
 * Presentation Intent Type (0008,0068; Philips marks its 3D/4D volumes FOR PROCESSING).
 */
export function writeUltrasoundOther(
  path: string,
  o: {
    sopClass: string;
    manufacturer: string;
    creator?: [number, string];
    frames?: number;
    presentationIntent?: string;
  },
): void {
  const uid = '1.2.826.0.1.3680043.9.7777.5.1';
  const frames = o.frames ?? 2;
  writePart10(path, o.sopClass, uid, [
    str(0x0008, 0x0016, 'UI', o.sopClass),
    str(0x0008, 0x0018, 'UI', uid),
    ...(o.presentationIntent ? [str(0x0008, 0x0068, 'CS', o.presentationIntent)] : []),
    str(0x0008, 0x0060, 'CS', 'US'),
    str(0x0008, 0x0070, 'LO', o.manufacturer),
    ...(o.creator ? [str(o.creator[0], 0x0010, 'LO', o.creator[1])] : []),
    ...pixelTags(4, 4, frames, 8),
    pixelData(new Uint8Array(16 * frames)),
  ]);
}
