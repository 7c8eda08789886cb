/**
 * DICOM cine MR: a folder of 2D images (one file per slice and phase; tags read with
 * @itk-wasm/dicom) or multi-frame Enhanced MR files (their frames placed by the functional
 * groups, dicomFrames.ts), grouped into slices by position along the slice normal and into phases by
 * trigger time, checked (one orientation, the same number of phases per slice, uniform slice
 * spacing, sizes under the caps) before any pixel is read; pixels through @itk-wasm/image-io.
 * The true oblique, anisotropic geometry is kept (LPS, as DICOM). No patient tag is read.
 */
import { HEART_RATE_BPM, isValid } from '../../app/shared/schema/fields.ts';
import { wasmFailure, type ImportFile, type ItkBackend } from './io.ts';
import { cross, dot, normalize } from '../../app/shared/math/vec3.ts';
import { checkGeometry, ImportError, type Volume } from './volume.ts';
import { num, readDicomHeader } from './dicomParse.ts';
import { listDicomSeries, seriesLine, TAGS } from './dicomSeries.ts';
import { frameInfos, frameReader, hasFunctionalGroups, T } from './dicomFrames.ts';
import { sourceSeries } from './dicomSource.ts';
import { dicomRate, type OwnRate } from './heartRate.ts';
import type { SourceSeries } from '../../app/shared/study/schema.ts';

/** Multi-frame SOP classes whose per-frame geometry lives in the functional groups (read). */
const MULTI_FRAME: Record<string, string> = {
  '1.2.840.10008.5.1.4.1.1.4.1': 'Enhanced MR Image Storage',
  '1.2.840.10008.5.1.4.1.1.4.4': 'Legacy Converted Enhanced MR Image Storage',
  '1.2.840.10008.5.1.4.1.1.2.1': 'Enhanced CT Image Storage',
  '1.2.840.10008.5.1.4.1.1.2.2': 'Legacy Converted Enhanced CT Image Storage',
};
/** Ultrasound SOP classes (dicomUltrasound.ts reads them as the ultrasound). */
export const US_SOP: Record<string, string> = {
  '1.2.840.10008.5.1.4.1.1.6.1': 'Ultrasound Image Storage',
  '1.2.840.10008.5.1.4.1.1.3.1': 'Ultrasound Multi-frame Image Storage',
  '1.2.840.10008.5.1.4.1.1.6.2': 'Enhanced US Volume Storage',
  '1.2.840.113543.6.6.1.3.10002': 'Philips QLAB Cartesian 3D/4D export',
};

/** One 2D image: a classic file, or one frame of a multi-frame file. */
interface Image {
  name: string;
  o: number[];
  p: number[];
  /** PixelSpacing: row spacing, column spacing. */
  ps: number[];
  rows: number;
  cols: number;
  thickness: number;
  /** Trigger time, ms (NaN when absent). */
  t: number;
  /** Order where trigger times are missing. */
  inst: number;
  hr: number;
  /** NominalInterval (or the frame's R-R Interval Time Nominal), ms: NaN when absent. */
  rr: number;
  read(): Promise<ArrayLike<number> | null>;
}

/**
 * A multi-frame file's frames as images: geometry from the per-frame (else shared) Plane
 * Position, Plane Orientation and Pixel Measures; time from the Cardiac Synchronization's
 * nominal trigger delay (else the temporal position index); the rate from HeartRate, the R-R
 * from NominalInterval (else the frame's R-R Interval Time Nominal).
 */
async function enhancedImages(file: ImportFile, itk: ItkBackend, what: string): Promise<Image[]> {
  const h = await readDicomHeader(file);
  if (!hasFunctionalGroups(h))
    throw new ImportError(
      'read DICOM',
      file.name,
      `a multi-frame file (${what}) without functional groups: no per-frame geometry to place its frames`,
    );
  const px = frameReader(file, h, itk);
  const hr = num(h.dataset, T.heartRate);
  const rr = num(h.dataset, T.nominalInterval);
  return frameInfos(h, file.name).map((f) => ({
    name: `${file.name} frame ${f.index + 1}`,
    o: f.orientation,
    p: f.position,
    ps: f.pixelSpacing,
    rows: px.rows,
    cols: px.columns,
    thickness: f.thickness,
    t: f.triggerMs,
    inst: Number.isFinite(f.temporalIndex) ? f.temporalIndex : f.index,
    hr,
    rr: Number.isFinite(rr) && rr > 0 ? rr : f.rrMs,
    read: () => px.read(f.index),
  }));
}

export interface Cine {
  phases: Volume[];
  /** Fractions of the R-R interval from the R wave (the first is the first trigger delay). */
  phaseTimes: number[];
  /** The rate the tags give, and which tag (null: the user's, `givenBpm`, stands alone). */
  heartRate: OwnRate | null;
  slices: number;
  /** The series' UIDs for the package's source block; null when they cannot be kept (warned). */
  source: SourceSeries | null;
  /** Its Modality (0008,0060) as the files say (null where they do not; ctImport.ts decides). */
  modality: string | null;
  /** What the import log says: files skipped, rates that disagree, a slice thickness used. */
  warnings: string[];
}

/** Heart rates across slices further apart than this are warned about, bpm. */
const HEART_RATE_SPREAD_BPM = 1;

const nums = (v: string | undefined) => (v ?? '').split('\\').map((x) => Number(x.trim()));

/**
 * `files`: the folder's files (hidden ones left out); `dir` names it in messages. A folder of
 * several series needs `series` (1-based, as listed by listDicomSeries / `--list`).
 */
export async function readDicomCine(
  dir: string,
  all: readonly ImportFile[],
  itk: ItkBackend,
  onFile?: (done: number, total: number) => void,
  pick?: number,
  /** Told the series' size before any pixel is read (the importer's memory budget may refuse). */
  beforePixels?: (voxelsPerPhase: number, phases: number) => void,
  /** The user's heart rate (--bpm): the phase times' where the tags give none. */
  givenBpm?: number,
): Promise<Cine> {
  const warnings: string[] = [];
  const listed = await listDicomSeries(dir, all, itk, onFile);
  if (listed.skipped.length)
    warnings.push(
      `${listed.skipped.length} file(s) skipped, not DICOM: ${listed.skipped.slice(0, 5).join(', ')}${listed.skipped.length > 5 ? ', …' : ''}`,
    );
  if (listed.series.length > 1 && pick === undefined)
    throw new ImportError(
      'read DICOM',
      dir,
      `${listed.series.length} series in this folder — choose one with --series N (or the app's series list): ${listed.series.map(seriesLine).join('; ')}`,
    );
  const chosen = listed.series.find((s) => s.index === (pick ?? 1));
  if (!chosen)
    throw new ImportError(
      'read DICOM',
      dir,
      `there is no series ${pick}: ${listed.series.map(seriesLine).join('; ')}`,
    );
  // Every image: a classic file is one, a multi-frame file holds many (its functional groups).
  const images: Image[] = [];
  for (const [i, { file, tags }] of chosen.tagged.entries()) {
    const sop = (tags.get(TAGS.sopClass) ?? '').trim().replace(/\0/g, '');
    const frames = Number(tags.get(TAGS.frames) ?? 1);
    if (US_SOP[sop])
      throw new ImportError(
        'read DICOM',
        file.name,
        `an ultrasound file (${US_SOP[sop]}): pass it as the ultrasound (--us), not as the MR`,
      );
    if (MULTI_FRAME[sop] || frames > 1) {
      images.push(...(await enhancedImages(file, itk, MULTI_FRAME[sop] ?? `${frames} frames`)));
      continue;
    }
    images.push({
      name: file.name,
      o: nums(tags.get(TAGS.orientation)),
      p: nums(tags.get(TAGS.position)),
      ps: nums(tags.get(TAGS.pixelSpacing)),
      rows: Number(tags.get(TAGS.rows)),
      cols: Number(tags.get(TAGS.columns)),
      thickness: Number(tags.get(TAGS.sliceThickness)),
      t: Number(tags.get(TAGS.triggerTime) ?? NaN),
      inst: Number(tags.get(TAGS.instance) ?? i),
      hr: Number(tags.get(TAGS.heartRate)),
      rr: Number(tags.get(TAGS.nominalInterval) ?? NaN),
      read: async () => {
        // Native pixels by byte range (dicomFrames.ts, as a multi-frame file's), compressed ones
        // through GDCM there; GDCM for the whole file only where our reader cannot read it.
        const own = await readDicomHeader(file).catch(() => null);
        if (own?.pixels) return frameReader(file, own, itk).read(0);
        let im;
        try {
          im = await itk.readDicomImage(file);
        } catch (err) {
          throw new ImportError(
            'read DICOM',
            file.name,
            `pixel data cannot be read (${wasmFailure(err)})`,
          );
        }
        return im.data as ArrayLike<number> | null;
      },
    });
  }
  type Entry = Image & { pos: number[]; s: number };
  const entries: Entry[] = [];
  let iop: number[] | null = null;
  let spacing: number[] | null = null;
  let size: [number, number] | null = null;
  let thickness = NaN;
  for (const im of images) {
    const f = im.name;
    const fail = (p: string): never => {
      throw new ImportError('read DICOM', f, p);
    };
    const { o, p, ps, rows, cols } = im;
    if (o.length !== 6 || o.some((x) => !Number.isFinite(x)))
      fail('ImageOrientationPatient (0020,0037) missing or malformed');
    if (p.length !== 3 || p.some((x) => !Number.isFinite(x)))
      fail('ImagePositionPatient (0020,0032) missing or malformed');
    if (ps.length !== 2 || ps.some((x) => !Number.isFinite(x)))
      fail('PixelSpacing (0028,0030) missing or malformed');
    if (!iop) {
      iop = o;
      spacing = ps;
      size = [cols, rows];
      // Direction columns: the row and column cosines and the slice normal (row-major 3×3).
      const n = cross([o[0]!, o[1]!, o[2]!], [o[3]!, o[4]!, o[5]!]);
      checkGeometry(
        f,
        [cols, rows, 1],
        [ps[1]!, ps[0]!, 1],
        [o[0]!, o[3]!, n[0], o[1]!, o[4]!, n[1], o[2]!, o[5]!, n[2]],
        'read DICOM',
      );
    } else {
      if (o.some((x, k) => Math.abs(x - iop![k]!) > 1e-3))
        fail('its orientation differs from the series (contradictory ImageOrientationPatient)');
      if (ps.some((x, k) => Math.abs(x - spacing![k]!) > 1e-4))
        fail('its PixelSpacing differs from the series');
      if (cols !== size![0] || rows !== size![1])
        fail(`its size ${cols}×${rows} differs from the series`);
    }
    const normal = cross([o[0]!, o[1]!, o[2]!], [o[3]!, o[4]!, o[5]!]);
    if (!Number.isFinite(thickness)) thickness = im.thickness;
    entries.push({
      ...im,
      pos: p,
      s: dot(p as [number, number, number], normal),
      hr: isValid(HEART_RATE_BPM, im.hr) ? im.hr : NaN,
    });
  }
  // Slices: positions along the normal (0.01 mm bins); phases: trigger time within a slice.
  const bySlice = new Map<number, Entry[]>();
  for (const e of entries) {
    const key = Math.round(e.s * 100);
    bySlice.set(key, [...(bySlice.get(key) ?? []), e]);
  }
  const slices = [...bySlice.entries()]
    .sort((a, b) => a[0] - b[0])
    .map(([, es]) =>
      es.sort((a, b) =>
        Number.isFinite(a.t) && Number.isFinite(b.t) ? a.t - b.t : a.inst - b.inst,
      ),
    );
  const nPhases = slices[0]!.length;
  for (const s of slices)
    if (s.length !== nPhases)
      throw new ImportError(
        'read DICOM',
        dir,
        `slice at ${s[0]!.s.toFixed(2)} mm has ${s.length} phases, others ${nPhases}: an incomplete or mixed series`,
      );
  const pos = slices.map((s) => s[0]!.s);
  const gaps = pos.slice(1).map((x, i) => x - pos[i]!);
  // One slice: its thickness is the only spacing there is (SliceThickness), said in the log.
  const one = Number.isFinite(thickness) && thickness > 0 ? thickness : 1;
  if (!gaps.length)
    warnings.push(
      Number.isFinite(thickness) && thickness > 0
        ? `one slice: its SliceThickness (${thickness} mm) is the grid's third spacing`
        : 'one slice and no SliceThickness (0018,0050): 1 mm assumed for the third spacing',
    );
  const gap = gaps.length ? gaps.reduce((a, b) => a + b, 0) / gaps.length : one;
  if (gaps.some((g) => Math.abs(g - gap) > 0.01 * gap + 0.01))
    throw new ImportError(
      'read DICOM',
      dir,
      `slice spacing is not uniform (${gaps.map((g) => g.toFixed(2)).join(', ')} mm)`,
    );
  const o = iop!;
  const rowDir = normalize([o[0]!, o[1]!, o[2]!]);
  const colDir = normalize([o[3]!, o[4]!, o[5]!]);
  const normal = cross(rowDir, colDir);
  const [cols, rows] = size!;
  const dx = spacing![1]!,
    dy = spacing![0]!;
  const origin = slices[0]![0]!.pos;
  const voxelToWorld = [
    rowDir[0] * dx,
    colDir[0] * dy,
    normal[0] * gap,
    origin[0]!,
    rowDir[1] * dx,
    colDir[1] * dy,
    normal[1] * gap,
    origin[1]!,
    rowDir[2] * dx,
    colDir[2] * dy,
    normal[2] * gap,
    origin[2]!,
    0,
    0,
    0,
    1,
  ];
  // Heart rate and phase times from one source: the first slice's own rate, with its own
  // trigger times; rates that differ across slices are said, with their spread. Found (or
  // refused, heartRate.ts) before any pixel is read.
  const rates = entries.map((e) => e.hr).filter(Number.isFinite);
  const first = slices[0]!.map((e) => e.hr).find(Number.isFinite);
  const heartRate = first ?? (rates.length ? rates[0]! : null);
  if (rates.length && Math.max(...rates) - Math.min(...rates) > HEART_RATE_SPREAD_BPM)
    warnings.push(
      `HeartRate (0018,1088) differs across slices: ${Math.min(...rates)}–${Math.max(...rates)} bpm; the phase times and the rate are the first slice's (${heartRate} bpm)`,
    );
  const own = dicomRate(
    dir,
    { heartRate, nominalMs: slices[0]!.map((e) => e.rr), triggerMs: slices[0]!.map((e) => e.t) },
    givenBpm,
    warnings,
  );
  // Phase times as fractions of the R-R interval from the R wave (the first phase's trigger
  // delay kept): trigger times where they make sense, else even.
  const rr = 60_000 / (own?.bpm ?? givenBpm!);
  const tt = slices[0]!.map((e) => e.t / rr);
  const even = Array.from({ length: nPhases }, (_, k) => k / nPhases);
  const valid = tt.every(
    (t, k) => Number.isFinite(t) && t >= 0 && t < 1 && (k === 0 || t > tt[k - 1]!),
  );
  const per = cols * rows;
  beforePixels?.(per * slices.length, nPhases);
  const phases: Volume[] = [];
  let done = all.length;
  for (let k = 0; k < nPhases; k++) {
    const data = new Float32Array(per * slices.length);
    for (const [z, s] of slices.entries()) {
      const e = s[k]!;
      const px = await e.read();
      if (!px || px.length !== per)
        throw new ImportError(
          'read DICOM',
          e.name,
          `pixel data holds ${px?.length ?? 0} values, not ${per}`,
        );
      for (let i = 0; i < per; i++) data[z * per + i] = Number(px[i]);
      onFile?.(++done, all.length + entries.length);
    }
    phases.push({ dims: [cols, rows, slices.length], spacing: [dx, dy, gap], voxelToWorld, data });
  }
  const source = sourceSeries(
    'mr',
    chosen.tagged.map(({ tags }) => ({
      study: tags.get(TAGS.study),
      series: tags.get(TAGS.series),
      sop: tags.get(TAGS.sopInstance),
      frameOfReference: tags.get(TAGS.frameOfReference),
    })),
    warnings,
  );
  return {
    phases,
    phaseTimes: valid ? tt : even,
    heartRate: own,
    slices: slices.length,
    source,
    modality: chosen.tagged[0]?.tags.get(TAGS.modality)?.trim() || null,
    warnings,
  };
}
