/**
 * 3D/4D ultrasound as DICOM, read by its standard tags (SlicerHeart's DICOM plugins are the
 * anchor for which variants exist and which tags matter):
 *   - Enhanced US Volume Storage (1.2.840.10008.5.1.4.1.1.6.2): frames are planes, placed by the
 *     per-frame (else shared) Plane Position / Orientation (Volume) and Pixel Measures, grouped
 *     into volumes by Temporal Position Index (else time offset); times from the R wave where
 *     every volume has a Nominal Cardiac Trigger Delay (Cardiac Synchronization), else from the
 *     first volume by the Temporal Position Time Offset.
 *   - Philips QLAB's Cartesian export (SOP class 1.2.840.113543.6.6.1.3.10002, or a US file with
 *     its private 3001 group): NumberOfFrames volumes of (3001,1001) slices, PhysicalDeltaX/Y and
 *     (3001,1003) in cm, FrameTime per volume, 8-bit voxels volume after volume.
 * Named and refused: the vendors' native 3D formats (GE's private MovieGroup, Philips's private
 * 200D data, and any other vendor's private data), which need the vendor's own decoder
 * (Image3dAPI), and 2D ultrasound (images and cine loops), which is not a volume (a Philips 2D
 * loop carries the 200D group too: it is told it is 2D, the 3D reason only as a condition).
 * Only the header is read first (`inspectUltrasoundDicom`), so a wrong file is refused before
 * the MR is read and its size counts in the import's memory budget.
 */
import type { ImportFile, ItkBackend } from './io.ts';
import { isImageName } from './io.ts';
import { isPart10, num, readDicomHeader, str, tag, type DicomHeader } from './dicomParse.ts';
import { frameInfos, frameReader, hasFunctionalGroups, T } from './dicomFrames.ts';
import { cross, dot, normalize } from '../../app/shared/math/vec3.ts';
import { checkGeometry, ImportError, type Volume } from './volume.ts';

const ENHANCED_US = '1.2.840.10008.5.1.4.1.1.6.2';
const PHILIPS_CARTESIAN = '1.2.840.113543.6.6.1.3.10002';
const US_2D: Record<string, string> = {
  '1.2.840.10008.5.1.4.1.1.6.1': 'Ultrasound Image Storage',
  '1.2.840.10008.5.1.4.1.1.3.1': 'Ultrasound Multi-frame Image Storage',
};
const PHILIPS_SLICES = tag(0x3001, 0x1001);
const PHILIPS_SLICE_CM = tag(0x3001, 0x1003);
const PHYSICAL_DELTA = [tag(0x0018, 0x602c), tag(0x0018, 0x602e)];
const PHYSICAL_UNITS = [tag(0x0018, 0x6024), tag(0x0018, 0x6026)];
const UNITS_CM = 3;
const PRESENTATION_INTENT = tag(0x0008, 0x0068);

/** Whether a picked ultrasound file is DICOM (by name, or by its Part 10 preamble). */
export async function isDicomFile(f: ImportFile): Promise<boolean> {
  if (/\.(dcm|dicom)$/i.test(f.name)) return true;
  return !isImageName(f.name) && (await isPart10(f));
}

type Kind = { kind: 'enhanced' | 'philips'; size: [number, number, number, number] };

/** A private group's creators, (gggg,0010)–(gggg,0015), joined (vendor names only). */
function creators(h: DicomHeader, group: number): string {
  return [0x10, 0x11, 0x12, 0x13, 0x14, 0x15]
    .map((e) => str(h.dataset, tag(group, e)) ?? '')
    .filter(Boolean)
    .join(' ');
}

/** An ultrasound volume's grid as the readers hand it on: axis-aligned, `dims` and `spacing`. */
const checkVolumeGeometry = (name: string, dims: number[], spacing: number[]) =>
  checkGeometry(name, dims, spacing, [1, 0, 0, 0, 1, 0, 0, 0, 1], 'read ultrasound');

/** How a reader of `name` gives up: an ImportError naming the file and the problem. */
const failReading =
  (name: string) =>
  (p: string): never => {
    throw new ImportError('read ultrasound', name, p);
  };

function classify(h: DicomHeader, name: string, after: string): Kind {
  const fail = failReading(name);
  const sop = str(h.dataset, T.sopClass) ?? '';
  const frames = num(h.dataset, T.frames) || 1;
  const rows = num(h.dataset, T.rows),
    cols = num(h.dataset, T.columns);
  if (sop === ENHANCED_US) {
    if (!hasFunctionalGroups(h))
      fail('an Enhanced US Volume without functional groups: no plane positions to stack');
    const infos = frameInfos(h, name, true);
    const volumes = new Set(infos.map((f) => volumeKey(f))).size;
    return { kind: 'enhanced', size: [cols, rows, frames / volumes, volumes] };
  }
  if (sop === PHILIPS_CARTESIAN || h.dataset.has(PHILIPS_SLICES)) {
    const slices = num(h.dataset, PHILIPS_SLICES);
    if (!(Number.isInteger(slices) && slices >= 1))
      fail('a Philips Cartesian export without its slice count (private tag 3001,1001)');
    return { kind: 'philips', size: [cols, rows, slices, frames] };
  }
  const manufacturer = (str(h.dataset, T.manufacturer) ?? '').slice(0, 64);
  // GE's private group 7FE1 sorts after the pixel data: its creator is looked for there too.
  if (/GEMS_Ultrasound_MovieGroup/i.test(creators(h, 0x7fe1) + after))
    fail(
      "GE 3D/4D ultrasound: its volumes are in GE's private MovieGroup (7FE1), which only GE's own decoder reads (Image3dAPI, as 3D Slicer's SlicerHeart uses it on Windows) — export Cartesian volumes from EchoPAC, or NRRD/NIfTI from 3D Slicer, and import those",
    );
  // Philips keeps its private 200D group in every ultrasound file, 2D loops too; its 3D/4D
  // volumes are the objects marked FOR PROCESSING (its DICOM conformance statement, EPIQ and
  // Affiniti 11). A 2D file is told it is 2D, with where a 3D acquisition's volumes would be.
  const philips = /Philips US Imaging/i.test(creators(h, 0x200d));
  const philips3d =
    "its volumes are in Philips's private 200D group (not publicly specified) — export them from QLAB as Cartesian DICOM (which this importer reads), or NRRD/NIfTI from 3D Slicer";
  const processing = /FOR PROCESSING/i.test(str(h.dataset, PRESENTATION_INTENT) ?? '');
  if (philips && (processing || !US_2D[sop]))
    fail(`Philips 3D/4D ultrasound as the scanner stores it: ${philips3d}`);
  if (US_2D[sop]) {
    const hint = philips
      ? `if it is from a 3D/4D acquisition, ${philips3d}`
      : manufacturer && 'any 3D data it carries is in private tags this importer cannot decode';
    const about = [manufacturer, hint].filter(Boolean).join('; ');
    fail(
      `${US_2D[sop]} without volume geometry: a 2D image or cine loop${about ? ` (${about})` : ''}, not a 3D volume`,
    );
  }
  return fail(
    `not an ultrasound volume (SOP class ${sop || 'missing'}${str(h.dataset, T.modality) ? `, modality ${str(h.dataset, T.modality)}` : ''})`,
  );
}

const volumeKey = (f: { temporalIndex: number; timeOffsetS: number }) =>
  Number.isFinite(f.temporalIndex)
    ? `i${f.temporalIndex}`
    : Number.isFinite(f.timeOffsetS)
      ? `t${f.timeOffsetS}`
      : 'one';

export interface UltrasoundDicom {
  volumes: Volume[];
  /**
   * Each volume's time, ms: from the R wave where `fromTrigger`, else from the first volume;
   * null when the files carry none.
   */
  timesMs: number[] | null;
  /** Whether the times are the volumes' cardiac trigger delays (from the R wave). */
  fromTrigger: boolean;
  heartRateBpm: number | null;
}

/** The first bytes after uncompressed pixel data, as text (where GE's private creator lies). */
async function afterPixels(file: ImportFile, h: DicomHeader): Promise<string> {
  if (!h.pixels || h.pixels.encapsulated) return '';
  const at = h.pixels.offset + h.pixels.length;
  const b = new Uint8Array(await file.blob.slice(at, at + 512).arrayBuffer());
  return String.fromCharCode(...b);
}

/** The headers only: each file's kind and size [cols, rows, slices, volumes]; refuses early. */
export async function inspectUltrasoundDicom(
  files: readonly ImportFile[],
): Promise<{ file: ImportFile; header: DicomHeader; kind: Kind }[]> {
  const out = [];
  for (const file of files) {
    const header = await readDicomHeader(file).catch((e: unknown) => {
      throw e instanceof ImportError ? new ImportError('read ultrasound', file.name, e.problem) : e;
    });
    const kind = classify(header, file.name, await afterPixels(file, header));
    const [c, r, s, v] = kind.size;
    checkGeometry(file.name, [c, r, s], [1, 1, 1], [1, 0, 0, 0, 1, 0, 0, 0, 1], 'read ultrasound');
    if (!(Number.isInteger(s) && v >= 1))
      throw new ImportError(
        'read ultrasound',
        file.name,
        `${c * r * s * v} frames do not make whole volumes`,
      );
    out.push({ file, header, kind });
  }
  return out;
}

/** The volumes of ultrasound DICOM files, or of the headers `inspectUltrasoundDicom` gave
 * (the importer inspects them first, before the MR: they are not read again). */
export async function readUltrasoundDicom(
  files: readonly ImportFile[] | Awaited<ReturnType<typeof inspectUltrasoundDicom>>,
  itk: ItkBackend,
  onVolume?: (done: number, total: number) => void,
): Promise<UltrasoundDicom> {
  const inspected = files.every((f) => 'header' in f)
    ? (files as Awaited<ReturnType<typeof inspectUltrasoundDicom>>)
    : await inspectUltrasoundDicom(files as readonly ImportFile[]);
  const total = inspected.reduce((a, i) => a + i.kind.size[3], 0);
  const volumes: Volume[] = [];
  const times: number[] = [];
  let timed = true;
  let fromTrigger = true;
  let heartRate: number | null = null;
  for (const { file, header, kind } of inspected) {
    const hr = num(header.dataset, T.heartRate);
    if (heartRate === null && hr > 0) heartRate = hr;
    const source = {
      file,
      h: header,
      k: kind,
      itk,
      tick: () => onVolume?.(volumes.length + 1, total),
    };
    const r = kind.kind === 'philips' ? await philips(source) : await enhanced(source);
    volumes.push(...r.volumes);
    if (r.timesMs && timed && inspected.length === 1) times.push(...r.timesMs);
    else timed = false;
    fromTrigger &&= r.fromTrigger;
  }
  const timesMs = timed && times.length ? times : null;
  return { volumes, timesMs, fromTrigger: !!timesMs && fromTrigger, heartRateBpm: heartRate };
}

/** What a reader of one file's volumes is given: the file, its header and kind, `tick` a volume. */
interface VolumeSource {
  file: ImportFile;
  h: DicomHeader;
  k: Kind;
  itk: ItkBackend;
  tick: () => void;
}
type FileVolumes = Pick<UltrasoundDicom, 'volumes' | 'timesMs' | 'fromTrigger'>;

async function philips({ file, h, k, tick }: VolumeSource): Promise<FileVolumes> {
  const fail = failReading(file.name);
  const [cols, rows, slices, n] = k.size;
  for (const u of PHYSICAL_UNITS)
    if (num(h.dataset, u) !== UNITS_CM)
      fail(`PhysicalUnits (0018,6024/6026) is ${num(h.dataset, u)}, not 3 (cm): spacing unknown`);
  const dx = num(h.dataset, PHYSICAL_DELTA[0]!) * 10,
    dy = num(h.dataset, PHYSICAL_DELTA[1]!) * 10,
    dz = num(h.dataset, PHILIPS_SLICE_CM) * 10;
  checkVolumeGeometry(file.name, [cols, rows, slices], [dx, dy, dz]);
  // The file's frames are volumes; a volume's bytes are its slices' rows in order.
  const per = cols * rows * slices;
  if (!h.pixels || h.pixels.encapsulated || h.pixels.length < per * n)
    fail(
      `its pixel data holds ${h.pixels?.length ?? 0} bytes, not ${per * n} (${n} volumes of ${cols}×${rows}×${slices} bytes)`,
    );
  const volumes: Volume[] = [];
  for (let v = 0; v < n; v++) {
    const buf = new Uint8Array(
      await file.blob
        .slice(h.pixels!.offset + v * per, h.pixels!.offset + (v + 1) * per)
        .arrayBuffer(),
    );
    volumes.push({
      dims: [cols, rows, slices],
      spacing: [dx, dy, dz],
      voxelToWorld: [dx, 0, 0, 0, 0, dy, 0, 0, 0, 0, dz, 0, 0, 0, 0, 1],
      data: Float32Array.from(buf),
    });
    tick();
  }
  const ft = num(h.dataset, T.frameTime);
  return { volumes, timesMs: ft > 0 ? volumes.map((_, v) => v * ft) : null, fromTrigger: false };
}

async function enhanced({ file, h, itk, tick }: VolumeSource): Promise<FileVolumes> {
  const fail = failReading(file.name);
  const infos = frameInfos(h, file.name, true);
  const px = frameReader(file, h, itk);
  const o = infos[0]!.orientation;
  if (o.length !== 6 || o.some((x) => !Number.isFinite(x)))
    fail('Image Orientation (Volume) (0020,9302) missing or malformed');
  for (const f of infos) {
    if (f.position.length !== 3 || f.position.some((x) => !Number.isFinite(x)))
      fail(`frame ${f.index + 1}: Image Position (Volume) (0020,9301) missing or malformed`);
    if (f.orientation.some((x, i) => Math.abs(x - o[i]!) > 1e-3))
      fail(`frame ${f.index + 1}: its orientation differs from frame 1's (not one stack)`);
  }
  const ps = infos[0]!.pixelSpacing;
  if (ps.length !== 2 || ps.some((x) => !(x > 0)))
    fail('PixelSpacing (0028,0030) missing or malformed');
  const rowDir = normalize([o[0]!, o[1]!, o[2]!]);
  const colDir = normalize([o[3]!, o[4]!, o[5]!]);
  const normal = cross(rowDir, colDir);
  const groups = new Map<string, typeof infos>();
  for (const f of infos) groups.set(volumeKey(f), [...(groups.get(volumeKey(f)) ?? []), f]);
  const ordered = [...groups.values()]
    .map((fs) =>
      fs.sort((a, b) => dot(a.position as never, normal) - dot(b.position as never, normal)),
    )
    .sort(
      (a, b) =>
        (a[0]!.temporalIndex || a[0]!.timeOffsetS || 0) -
        (b[0]!.temporalIndex || b[0]!.timeOffsetS || 0),
    );
  const slices = ordered[0]!.length;
  if (ordered.some((fs) => fs.length !== slices))
    fail(
      `its volumes hold different numbers of planes (${ordered.map((fs) => fs.length).join(', ')})`,
    );
  const along = ordered[0]!.map((f) => dot(f.position as never, normal));
  const gaps = along.slice(1).map((x, i) => x - along[i]!);
  const declared = infos[0]!.spacingBetween;
  const dz = gaps.length
    ? gaps.reduce((a, b) => a + b, 0) / gaps.length
    : declared > 0
      ? declared
      : 1;
  if (gaps.some((g) => Math.abs(g - dz) > 0.01 * dz + 0.01))
    fail(`its planes are not evenly spaced (${gaps.map((g) => g.toFixed(2)).join(', ')} mm)`);
  if (declared > 0 && Math.abs(declared - dz) > 0.01 * dz + 0.01)
    fail(`SpacingBetweenSlices says ${declared} mm, its plane positions ${dz.toFixed(3)} mm`);
  const [cols, rows] = [px.columns, px.rows];
  const dx = ps[1]!,
    dy = ps[0]!;
  checkVolumeGeometry(file.name, [cols, rows, slices], [dx, dy, dz]);
  const p0 = ordered[0]![0]!.position;
  const voxelToWorld = [
    rowDir[0] * dx,
    colDir[0] * dy,
    normal[0] * dz,
    p0[0]!,
    rowDir[1] * dx,
    colDir[1] * dy,
    normal[1] * dz,
    p0[1]!,
    rowDir[2] * dx,
    colDir[2] * dy,
    normal[2] * dz,
    p0[2]!,
    0,
    0,
    0,
    1,
  ];
  const per = cols * rows;
  const volumes: Volume[] = [];
  for (const fs of ordered) {
    const data = new Float32Array(per * slices);
    for (const [z, f] of fs.entries()) data.set(await px.read(f.index), z * per);
    volumes.push({ dims: [cols, rows, slices], spacing: [dx, dy, dz], voxelToWorld, data });
    tick();
  }
  const triggers = ordered.map((fs) => fs[0]!.triggerMs);
  if (triggers.every(Number.isFinite)) return { volumes, timesMs: triggers, fromTrigger: true };
  const offsets = ordered.map((fs) => fs[0]!.timeOffsetS);
  const timed = offsets.every(Number.isFinite);
  const timesMs = timed ? offsets.map((t) => (t - offsets[0]!) * 1000) : null;
  return { volumes, timesMs, fromTrigger: false };
}

/**
 * Volume times as fractions of the R-R interval at `bpm`: ms from the R wave where `fromTrigger`
 * (the files' trigger delays), else from the first volume, taken as the R wave. Volumes past one
 * cycle are left out, said.
 */
export function usPhaseTimes(
  timesMs: number[],
  bpm: number,
  warnings: string[],
  fromTrigger = false,
): { times: number[]; keep: number } {
  const rr = 60_000 / bpm;
  const keep = timesMs.filter((t) => t < rr).length;
  if (keep < timesMs.length)
    warnings.push(
      `the ultrasound loop spans ${(timesMs[timesMs.length - 1]! / rr).toFixed(2)} cycles at ${bpm} bpm: its first ${keep} volumes (one R-R interval) are kept`,
    );
  warnings.push(
    fromTrigger
      ? 'ultrasound volume times from the DICOM (the cardiac trigger delays)'
      : 'ultrasound volume times from the DICOM (FrameTime or temporal offsets); its first volume is taken as the R wave (no trigger in the file) — give the phase times to correct that',
  );
  return { times: timesMs.slice(0, keep).map((t) => t / rr), keep };
}
