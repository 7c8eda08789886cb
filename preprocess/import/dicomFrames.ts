/**
 * The frames of a multi-frame DICOM file: each frame's geometry and timing from the functional
 * groups (per-frame first, then shared), in the patient frame (Enhanced MR: Plane Position /
 * Orientation) or the volume frame (Enhanced US Volume: Plane Position / Orientation (Volume)),
 * and each frame's pixels read on demand — native pixel data by its byte range, compressed
 * (encapsulated) pixel data through GDCM once for the whole file. The modality value
 * transformation (rescale slope and intercept) is applied per frame.
 */
import { wasmFailure, type ImportFile, type ItkBackend } from './io.ts';
import { frameGroups, items, num, nums, str, tag, type DicomHeader } from './dicomParse.ts';
import { ImportError } from './volume.ts';

export const T = {
  sopClass: tag(0x0008, 0x0016),
  modality: tag(0x0008, 0x0060),
  manufacturer: tag(0x0008, 0x0070),
  frames: tag(0x0028, 0x0008),
  rows: tag(0x0028, 0x0010),
  columns: tag(0x0028, 0x0011),
  samples: tag(0x0028, 0x0002),
  photometric: tag(0x0028, 0x0004),
  bitsAllocated: tag(0x0028, 0x0100),
  pixelRepresentation: tag(0x0028, 0x0103),
  heartRate: tag(0x0018, 0x1088),
  nominalInterval: tag(0x0018, 0x1062),
  frameTime: tag(0x0018, 0x1063),
  pixelSpacing: tag(0x0028, 0x0030),
  sliceThickness: tag(0x0018, 0x0050),
  spacingBetweenSlices: tag(0x0018, 0x0088),
  position: tag(0x0020, 0x0032),
  orientation: tag(0x0020, 0x0037),
  rescaleIntercept: tag(0x0028, 0x1052),
  rescaleSlope: tag(0x0028, 0x1053),
  // functional-group macros and their contents
  pixelMeasures: tag(0x0028, 0x9110),
  planePosition: tag(0x0020, 0x9113),
  planeOrientation: tag(0x0020, 0x9116),
  planePositionVolume: tag(0x0020, 0x930e),
  planeOrientationVolume: tag(0x0020, 0x930f),
  positionVolume: tag(0x0020, 0x9301),
  orientationVolume: tag(0x0020, 0x9302),
  cardiacSync: tag(0x0018, 0x9118),
  triggerDelay: tag(0x0020, 0x9153),
  rrNominal: tag(0x0020, 0x9251),
  frameContent: tag(0x0020, 0x9111),
  temporalIndex: tag(0x0020, 0x9128),
  stackId: tag(0x0020, 0x9056),
  temporalPosition: tag(0x0020, 0x9310),
  timeOffset: tag(0x0020, 0x930d),
  valueTransform: tag(0x0028, 0x9145),
};

export interface FrameInfo {
  index: number;
  /** ImagePositionPatient, or ImagePositionVolume for a US volume. */
  position: number[];
  orientation: number[];
  /** Row spacing, column spacing (DICOM's order). */
  pixelSpacing: number[];
  thickness: number;
  spacingBetween: number;
  /** Nominal cardiac trigger delay, ms (NaN when absent). */
  triggerMs: number;
  /** R-R Interval Time Nominal, ms (NaN when absent). */
  rrMs: number;
  /** Temporal position index (NaN when absent). */
  temporalIndex: number;
  /** Temporal position time offset, s (NaN when absent). */
  timeOffsetS: number;
  stack: string;
}

/** Every frame's geometry and timing; `volume` reads the US volume frame's macros. */
export function frameInfos(h: DicomHeader, name: string, volume = false): FrameInfo[] {
  const n = num(h.dataset, T.frames);
  if (!(Number.isInteger(n) && n >= 1))
    throw new ImportError(
      'read DICOM',
      name,
      `NumberOfFrames (0028,0008) is ${str(h.dataset, T.frames) ?? 'missing'}`,
    );
  const g = frameGroups(h);
  if (g.perFrameCount && g.perFrameCount !== n)
    throw new ImportError(
      'read DICOM',
      name,
      `${g.perFrameCount} per-frame functional group items for ${n} frames`,
    );
  const top = h.dataset;
  return Array.from({ length: n }, (_, i) => {
    const pm = g.macro(i, T.pixelMeasures);
    const pos = volume
      ? nums(g.macro(i, T.planePositionVolume), T.positionVolume)
      : nums(g.macro(i, T.planePosition), T.position);
    const ori = volume
      ? nums(g.macro(i, T.planeOrientationVolume), T.orientationVolume)
      : nums(g.macro(i, T.planeOrientation), T.orientation);
    const fc = g.macro(i, T.frameContent);
    return {
      index: i,
      position: pos.length ? pos : nums(top, T.position),
      orientation: ori.length ? ori : nums(top, T.orientation),
      pixelSpacing: nums(pm, T.pixelSpacing).length
        ? nums(pm, T.pixelSpacing)
        : nums(top, T.pixelSpacing),
      thickness: num(pm, T.sliceThickness),
      spacingBetween: num(pm, T.spacingBetweenSlices),
      triggerMs: num(g.macro(i, T.cardiacSync), T.triggerDelay),
      rrMs: num(g.macro(i, T.cardiacSync), T.rrNominal),
      temporalIndex: num(fc, T.temporalIndex),
      timeOffsetS: num(g.macro(i, T.temporalPosition), T.timeOffset),
      stack: str(fc, T.stackId) ?? '',
    };
  });
}

/**
 * Each frame's pixels as floats (rescaled), read when asked: native data by byte range; an
 * encapsulated file through GDCM (`itk.readDicomImage`) once, kept for its other frames.
 */
export function frameReader(
  file: ImportFile,
  h: DicomHeader,
  itk: ItkBackend,
): { rows: number; columns: number; frames: number; read(frame: number): Promise<Float32Array> } {
  const ds = h.dataset;
  const fail = (p: string): never => {
    throw new ImportError('read DICOM', file.name, p);
  };
  const rows = num(ds, T.rows),
    columns = num(ds, T.columns),
    frames = num(ds, T.frames) || 1;
  const samples = num(ds, T.samples) || 1;
  const photometric = str(ds, T.photometric) ?? 'MONOCHROME2';
  const bits = num(ds, T.bitsAllocated);
  const signed = num(ds, T.pixelRepresentation) === 1;
  if (!(rows > 0 && columns > 0)) fail('Rows/Columns (0028,0010/0011) missing');
  if (samples !== 1 || !photometric.startsWith('MONOCHROME'))
    fail(
      `its pixels are ${photometric} with ${samples} samples: a colour image (a screen capture or a 2D cine loop), not grey-scale volume data`,
    );
  if (bits !== 8 && bits !== 16) fail(`BitsAllocated ${bits}: 8 or 16 expected`);
  if (!h.pixels) fail('it has no pixel data (7FE0,0010)');
  const per = rows * columns;
  const g = frameGroups(h);
  const rescale = (i: number) => {
    const vt = g.macro(i, T.valueTransform);
    const slope = num(vt, T.rescaleSlope) || num(ds, T.rescaleSlope) || 1;
    const icept = num(vt, T.rescaleIntercept) || num(ds, T.rescaleIntercept) || 0;
    return [slope, icept] as const;
  };
  const invert = photometric === 'MONOCHROME1';
  const finish = (raw: ArrayLike<number>, i: number) => {
    const [slope, icept] = rescale(i);
    const out = new Float32Array(per);
    for (let k = 0; k < per; k++) out[k] = (invert ? -1 : 1) * (Number(raw[k]) * slope + icept);
    return out;
  };
  let decoded: Promise<ArrayLike<number>> | null = null;
  return {
    rows,
    columns,
    frames,
    async read(i) {
      const p = h.pixels!;
      if (!p.encapsulated) {
        const bytes = per * (bits / 8);
        if (p.length < bytes * frames)
          fail(
            `its pixel data holds ${p.length} bytes, not ${bytes * frames} for ${frames} frames`,
          );
        const buf = await file.blob
          .slice(p.offset + i * bytes, p.offset + (i + 1) * bytes)
          .arrayBuffer();
        const raw =
          bits === 8 ? new Uint8Array(buf) : signed ? new Int16Array(buf) : new Uint16Array(buf);
        return finish(raw, i);
      }
      decoded ??= itk.readDicomImage(file).then(
        (im) => {
          if (!im.data || im.data.length !== per * frames)
            fail(
              `its compressed pixel data (${h.transferSyntax}) decodes to ${im.data?.length ?? 0} values, not ${per * frames}`,
            );
          return im.data as ArrayLike<number>;
        },
        (e: unknown) =>
          fail(
            `its compressed pixel data (${h.transferSyntax}) cannot be decoded (${wasmFailure(e)})`,
          ),
      );
      const all = await decoded;
      // Compressed frames are decoded already rescaled by GDCM; only the sign flip remains.
      const out = new Float32Array(per);
      for (let k = 0; k < per; k++) out[k] = (invert ? -1 : 1) * Number(all[i * per + k]);
      return out;
    },
  };
}

/** Whether a data set has the functional groups a multi-frame file carries. */
export const hasFunctionalGroups = (h: DicomHeader) =>
  items(h.dataset, tag(0x5200, 0x9230)).length > 0 ||
  items(h.dataset, tag(0x5200, 0x9229)).length > 0;
