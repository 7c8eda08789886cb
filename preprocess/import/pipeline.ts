/**
 * The import pipeline: scanner files in, a study package out (the shared writer, committed
 * atomically: a failure at any step leaves nothing at the output).
 *
 *   read + validate → MR: robust 8-bit window over all phases
 *   US: window → median 3³ → threshold 100/255 → field-of-view crop → Mattes-MI rigid to the
 *       end-diastolic MR (multi-resolution) → per phase, starting from it
 *   ED labels → B-spline ED → phase k → masks through the transform → Gaussian → soft u8 masks
 *   (or a DICOM SEG of every phase: its masks as they are, labels.ts) → writeStudy
 *
 * It reads ImportFiles and writes a StudySink through an ItkBackend, so it runs unchanged in Node
 * (nodeImport.ts: paths and a folder) and in the browser's import worker (picked files, and a
 * package kept in IndexedDB).
 */
import { writeStudy, type StudyDescription } from '../../app/shared/study/writer.ts';
import type { Channel, SourceSeries } from '../../app/shared/study/schema.ts';
import { CT_VALUES } from '../../app/shared/schema/ctValues.ts';
import { ctWindow, looksLikeHu, scannerOf } from './ctImport.ts';
import { datasetUids, sourceSeries } from './dicomSource.ts';
import type { StudySink } from '../../app/shared/study/io.ts';
import { readDicomCine } from './dicom.ts';
import { checkGivenRate, chooseRate, imageRate, type OwnRate } from './heartRate.ts';
import { inspectUltrasoundDicom, readUltrasoundDicom, usPhaseTimes } from './dicomUltrasound.ts';
import {
  checkBudget,
  DEFAULT_MEMORY_BUDGET,
  estimateImportBytes,
  ultrasoundDicomFiles,
} from './budget.ts';
export { DEFAULT_MEMORY_BUDGET, estimateImportBytes } from './budget.ts';
import type { ImportFile, ItkBackend } from './io.ts';
import { percentiles, quantize } from './filters.ts';
import { signedDistance, softFromDistance, truncationMm } from './distance.ts';
import { inspectImage, readImageFile, type GeometrySource } from './formats.ts';
import { inspectLabels, labelVoxels, readLabels } from './labels.ts';
import { DEFAULT_BSPLINE, propagateMasks } from './register.ts';
import { registerUltrasound } from './registerSequence.ts';
import { MASK_CHANNELS } from '../../app/shared/schema/channels.ts';
import { gridOf, ImportError, sameGrid, type Volume } from './volume.ts';

import type { ImportInput, ImportReport } from './importTypes.ts';

export type * from './importTypes.ts';

/** The segmented structures, label values 1..n in texel order (the channel table's masks). */
export const STRUCTURES = MASK_CHANNELS;
/** The seed's ultrasound threshold, on the 8-bit windowed intensities. */
export { US_THRESHOLD } from './register.ts';
/** The soft masks' edge: the profile of a boundary blurred by a Gaussian of this σ (mm). */
export const MASK_SIGMA_MM = 1.2;
/**
 * The ultrasound's window to 8 bits: these percentiles over all its volumes (the speckle's
 * brightest 0.2 % clipped), as the MR's are its 0.5–99.5 %. 8-bit DICOM is windowed too.
 */
export const US_WINDOW_PERCENTILES = [0.5, 99.8] as const;

async function readPhases(
  files: ImportFile[],
  itk: ItkBackend,
  what: string,
  onFile?: (f: number) => void,
  warnings?: string[],
  geometry?: GeometrySource,
) {
  const out: Volume[] = [];
  for (const [i, f] of files.entries()) {
    out.push(...(await readImageFile(f, itk, { warnings, geometry })));
    onFile?.((i + 1) / files.length);
  }
  if (!out.length) throw new ImportError('read', null, `no ${what} volumes`);
  for (const [k, v] of out.entries())
    if (!sameGrid(v, out[0]!))
      throw new ImportError(
        'read',
        files[Math.min(k, files.length - 1)]!.name,
        `${what} phase ${k} is on another grid than phase 0`,
      );
  return out;
}

function evenTimes(n: number) {
  return Array.from({ length: n }, (_, k) => k / n);
}

/** Import into `sink` (committed at the end; aborted, with nothing visible, on any failure). */
export async function importStudy(
  opt: ImportInput,
  sink: StudySink,
  itk: ItkBackend,
): Promise<ImportReport> {
  try {
    return await importInto(opt, sink, itk);
  } catch (e) {
    await sink.abort();
    throw e;
  }
}

async function importInto(
  opt: ImportInput,
  sink: StudySink,
  itk: ItkBackend,
): Promise<ImportReport> {
  const seconds: Record<string, number> = {};
  // Weights of the steps in the overall progress (their share of a typical import's time).
  // Only the steps this import runs count, so the bar and the ETA do not jump over absent ones.
  const hasUs = !!opt.us?.length,
    hasLabels = !!opt.labels;
  const raw = {
    read: 0.1,
    quantize: 0.03,
    us: hasUs ? 0.3 : 0,
    masks: hasLabels ? 0.5 : 0,
    // An MR-only import is mostly reading and writing (Sunnybrook: 4 s and 2.5 s).
    write: hasUs || hasLabels ? 0.07 : 0.04,
  };
  const sum = Object.values(raw).reduce((a, b) => a + b, 0);
  const W = Object.fromEntries(Object.entries(raw).map(([k, v]) => [k, v / sum])) as typeof raw;
  let base = 0;
  const report = (step: string, within: number, weight: number) =>
    opt.onProgress?.({ step, fraction: Math.min(1, base + weight * within) });
  const phase = async <T>(
    step: string,
    weight: number,
    fn: (p: (f: number) => void) => Promise<T>,
  ) => {
    if (opt.signal?.aborted) throw new ImportError(step, null, 'cancelled');
    const t0 = performance.now();
    report(step, 0, weight);
    const r = await fn((f) => {
      if (opt.signal?.aborted) throw new ImportError(step, null, 'cancelled');
      report(step, f, weight);
    });
    seconds[step] = (performance.now() - t0) / 1000;
    base += weight;
    return r;
  };

  // ---- a SEG's and ultrasound DICOM's headers and the memory budget, before any voxel is read ----
  const warnings: string[] = [];
  const budget = opt.memoryBudgetBytes ?? DEFAULT_MEMORY_BUDGET;
  const usDicom = await ultrasoundDicomFiles(opt.us ?? [], warnings);
  const usInspected = usDicom ? await inspectUltrasoundDicom(usDicom) : null;
  const seg = opt.labels ? await inspectLabels(opt.labels) : null;
  const sources: (SourceSeries | null)[] = [];
  const usHeaders = usInspected
    ? usInspected.map((u) => ({
        size: [u.kind.size[0], u.kind.size[1], u.kind.size[2] * u.kind.size[3]],
      }))
    : await Promise.all((opt.us ?? []).map((f) => inspectImage(f, 'image', opt.geometry)));
  // A DICOM MR's size is known once its tags are read (readDicomCine's beforePixels, below,
  // checks the whole import again then); until then the other inputs are checked alone.
  const mrHeaders =
    opt.mrDicomFolder === undefined
      ? await Promise.all(opt.mr.map((f) => inspectImage(f, 'image', opt.geometry)))
      : [];
  const labelCount = opt.labels ? await labelVoxels(opt.labels, seg, opt.geometry) : 0;
  /** The whole import against the budget, with the MR's headers (a phase each for DICOM). */
  const checkAll = (mr: readonly { size: readonly number[] }[]) =>
    checkBudget(estimateImportBytes([...mr, ...usHeaders], labelCount, mr.length), budget);
  checkAll(mrHeaders);
  // The heart rate, the files' or the user's, never made up (heartRate.ts): an image MR's from
  // its headers, so a refusal comes before any voxel is read (a DICOM cine's before its pixels).
  checkGivenRate(opt.heartRateBpm);
  const imageBpm =
    opt.mrDicomFolder === undefined
      ? imageRate(
          opt.mr.map((f, i) => ({ name: f.name, header: mrHeaders[i]! })),
          opt.heartRateBpm,
          warnings,
        )
      : null;

  // ---- read + validate ----
  const { mr, mrTimes, bpm, modality } = await phase('read MR', W.read * 0.6, async (p) => {
    if (opt.mrDicomFolder !== undefined) {
      const cine = await readDicomCine(
        opt.mrDicomFolder,
        opt.mr,
        itk,
        (d, n) => p(d / n),
        opt.series,
        (voxels, phases) => checkAll(Array.from({ length: phases }, () => ({ size: [voxels] }))),
        opt.heartRateBpm,
      );
      warnings.push(...cine.warnings);
      sources.push(cine.source);
      return {
        mr: cine.phases,
        mrTimes: cine.phaseTimes,
        bpm: cine.heartRate,
        modality: cine.modality,
      };
    }
    const v = await readPhases(opt.mr, itk, 'MR', p, warnings, opt.geometry);
    return {
      mr: v,
      mrTimes: evenTimes(v.length),
      bpm: imageBpm as OwnRate | null,
      modality: null,
    };
  });
  // MR or CT: the series' own Modality, else the user's choice (ctImport.ts).
  const scanner = scannerOf(modality, opt.modality, opt.mrDicomFolder ?? null);
  // The playback and every phase time stand on it.
  const heartRateBpm = chooseRate(bpm, opt.heartRateBpm, warnings);
  const ed = opt.edPhase ?? 0;
  if (!(ed >= 0 && ed < mr.length))
    throw new ImportError(
      'read MR',
      null,
      `end-diastolic phase ${ed} does not exist (${mr.length} phases)`,
    );
  let usFromDicom: number[] | null = null;
  let us: Volume[] = [];
  if (opt.us?.length)
    us = await phase('read ultrasound', W.read * 0.3, async (p) => {
      if (!usInspected) return readPhases(opt.us!, itk, 'ultrasound', p, warnings, opt.geometry);
      const r = await readUltrasoundDicom(usInspected, itk, (d, n) => p(d / n));
      if (!r.timesMs || opt.usTimes) return r.volumes;
      const t = usPhaseTimes(r.timesMs, r.heartRateBpm ?? heartRateBpm, warnings, r.fromTrigger);
      usFromDicom = t.times;
      return r.volumes.slice(0, t.keep);
    });
  if (usInspected)
    sources.push(
      sourceSeries(
        'us',
        usInspected.map((u) => datasetUids(u.header.dataset)),
        warnings,
      ),
    );
  const usTimes = opt.usTimes ?? usFromDicom ?? evenTimes(us.length);
  if (us.length && usTimes.length !== us.length)
    throw new ImportError(
      'read ultrasound',
      null,
      `${usTimes.length} phase times for ${us.length} volumes`,
    );
  if (usTimes.some((t, k) => !(t >= 0 && t < 1) || (k > 0 && t <= usTimes[k - 1]!)))
    throw new ImportError(
      'read ultrasound',
      null,
      'phase times must increase strictly within [0, 1)',
    );
  const labels = opt.labels
    ? await phase('read labels', W.read * 0.1, () =>
        readLabels(
          opt.labels!,
          seg,
          itk,
          {
            grid: mr[ed]!,
            delaysMs: mrTimes.map((t) => (t * 60_000) / heartRateBpm),
            ed,
            source: sources.find((s) => s?.role === 'mr') ?? null,
          },
          warnings,
          opt.geometry,
        ),
      )
    : null;

  // ---- intensities to 8 bits, one window per modality over all its phases ----
  const { mr8, us8 } = await phase('quantize', W.quantize, async () => {
    let [lo, hi] = scanner === 'CT' ? ctWindow(mr, warnings) : percentiles(mr, 0.5, 99.5);
    if (scanner === 'MR') looksLikeHu(lo, warnings);
    if (!(hi > lo)) {
      // Not constant unless every voxel is the same: a sparse volume (a mask, a few bright
      // voxels) is windowed on its whole range instead, and the log says so.
      const [min, max] = percentiles(mr, 0, 100);
      if (!(max > min))
        throw new ImportError(
          'quantize',
          null,
          `the MR volume is constant (every voxel is ${min})`,
        );
      warnings.push(
        `the MR volume is sparse (over 99 % of its voxels are ${lo}): windowed on its full range ${min}–${max}, not its 0.5–99.5 % percentiles`,
      );
      [lo, hi] = [min, max];
    }
    const [ulo, uhi] = us.length ? percentiles(us, ...US_WINDOW_PERCENTILES) : [0, 1];
    return { mr8: mr.map((v) => quantize(v, lo, hi)), us8: us.map((v) => quantize(v, ulo, uhi)) };
  });
  // The raw voxels are not needed past this point: only their grids are kept, so the read
  // phases' memory (the readers' buffers) is released before registration and writing.
  const mrGrids = mr.map(({ data: _d, ...g }) => g);
  const usGrids = us.map(({ data: _d, ...g }) => g);
  mr.length = 0;
  us.length = 0;
  const as = (g: Omit<Volume, 'data'>, d: Uint8Array): Volume => ({
    ...g,
    data: Float32Array.from(d),
  });
  /** A windowed MR phase as a float volume, made when registration asks for it. */
  const mrQ = (k: number) => as(mrGrids[k]!, mr8[k]!);

  // ---- ultrasound → MR ----
  const usToMr: number[][] = [];
  let rigidSeconds = 0;
  if (us8.length)
    await phase('register ultrasound', W.us, async (p) => {
      const r = await registerUltrasound(
        itk,
        us8.map((d, j) => as(usGrids[j]!, d)),
        mrQ,
        {
          usTimes,
          mrTimes,
          init: opt.usToMrInit,
          rigid: opt.rigid,
          onPhase: (done) => p(done / us8.length),
        },
      );
      usToMr.push(...r.usToMr);
      rigidSeconds += r.seconds;
      if (r.start !== 'the given start')
        warnings.push(
          `the ultrasound's own frame did not place it on the MR: registered from ${r.start} (usInit.ts) — check the fused view`,
        );
    });

  // ---- segmentation: ED labels carried to every phase, or a SEG's phases as they are ----
  const soft: Uint8Array[][] = labels?.kind === 'phases' ? labels.masks : []; // [phase][structure]
  if (labels?.kind === 'ed') {
    const edMap = labels.labels;
    await phase('propagate segmentation', W.masks, async (p) => {
      // Each structure as its signed distance (distance.ts), truncated, warped, and read back
      // soft with its 50 % level on the boundary: the end-diastolic phase's masks alike.
      const band = truncationMm(edMap.spacing);
      const fields = STRUCTURES.map((s) =>
        signedDistance(edMap.dims, edMap.spacing, (i) => edMap.data[i] === s.label, band),
      );
      const soft1 = (phi: Float32Array) => softFromDistance(phi, MASK_SIGMA_MM);
      const fixed = mrQ(ed);
      for (let k = 0; k < mr8.length; k++) {
        if (k === ed) soft[k] = fields.map(soft1);
        else {
          const bs = opt.bspline ?? DEFAULT_BSPLINE;
          const r = await propagateMasks(itk, fixed, mrQ(k), { grid: edMap, fields }, bs);
          soft[k] = r.distances.map(soft1);
        }
        p((k + 1) / mr8.length);
      }
    });
  }

  // ---- the package ----
  const channels: Channel[] = [{ id: 'mr', kind: 'intensity', modality: 'mr' }];
  if (labels)
    for (const s of STRUCTURES)
      channels.push({ id: s.id, kind: 'mask', modality: 'mr', structure: s.structure });
  if (us8.length) channels.push({ id: 'us', kind: 'intensity', modality: 'us' });
  const desc: StudyDescription = {
    label: opt.label ?? 'Imported study',
    heartRateBpm,
    grids: { mr: gridOf(mrGrids[0]!), ...(us8.length ? { us: gridOf(usGrids[0]!) } : {}) },
    modalities: {
      mr: {
        grid: 'mr',
        phaseTimes: mrTimes,
        ...(scanner === 'CT' ? { scanner, values: CT_VALUES } : {}),
      },
      ...(us8.length ? { us: { grid: 'us', phaseTimes: usTimes } } : {}),
    },
    channels,
    ...(us8.length ? { registration: { method: 'elastix-mattes-mi-rigid', usToMr } } : {}),
  };
  const source = sources.filter((s) => s !== null);
  if (source.length) desc.source = { series: source };
  await phase('write package', W.write, async (p) => {
    const idx = Object.fromEntries(STRUCTURES.map((s, i) => [s.id, i])) as Record<string, number>;
    await writeStudy(
      sink,
      desc,
      (ch, k) => (ch === 'mr' ? mr8[k]! : ch === 'us' ? us8[k]! : soft[k]![idx[ch]!]!),
      (done, total) => p(done / total),
    );
  });
  opt.onProgress?.({ step: 'done', fraction: 1 });
  return {
    warnings,
    mrPhases: mr8.length,
    usPhases: us8.length,
    usToMr,
    seconds,
    rigidSecondsPerPhase: us8.length ? rigidSeconds / us8.length : 0,
  };
}
