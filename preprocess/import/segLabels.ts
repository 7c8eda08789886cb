/**
 * A DICOM SEG given as the study's labels (issue 32, part 5: `--labels seg.dcm`, or a SEG series
 * picked from a PACS), placed on the MR it segments:
 *
 * - the same study and Frame of Reference as the MR series (both from the package's `source`
 *   reading of the MR), else refused by name; an MR read from other files has no UIDs to
 *   compare, so the SEG is placed by its positions alone (warned);
 * - segments to the three mask channels by their Segmented Property Type (dicomCodes.ts
 *   `segmentChannel`: Atrium's codes, or SNOMED CT's left atrium, aorta, LV myocardium, right
 *   atrium and right ventricle; two segments of one channel are joined); the others named in a
 *   warning and left out;
 * - each frame onto an MR slice by its Plane Position (Patient): its first pixel and the ends
 *   of its first row and column must land on voxel centres of one slice within 0.05 voxel (so
 *   orientation and pixel spacing are checked too), else the frame is refused by number;
 * - phases by the temporal dimension of its Dimension Index Values (else Temporal Position
 *   Index, else trigger delay): as many as the MR's — each phase's masks come from the SEG, as
 *   they are (a second smoothing would move the boundary the SEG holds) — or one, taken as the
 *   end-diastolic phase's label map and propagated as a label map is.
 *
 * Portable, pure but for reading the file.
 */
import { invertAffine, transformPoint } from '../../app/shared/math/mat4.ts';
import { MASK_CHANNELS } from '../../app/shared/schema/channels.ts';
import type { SourceSeries } from '../../app/shared/study/schema.ts';
import type { SegFrame, Segmentation } from './dicomSeg.ts';
import { tag } from './dicomParse.ts';
import { ImportError, type Volume } from './volume.ts';

/** The MR the SEG must lie on. */
export interface MrTarget {
  grid: Omit<Volume, 'data'>;
  /** Each MR phase's trigger delay from the R wave, ms. */
  delaysMs: readonly number[];
  ed: number;
  /** The MR series' UIDs where it was read from DICOM. */
  source: SourceSeries | null;
}

export type SegLabels =
  /** Every phase's masks, `[phase][channel]` in MASK_CHANNELS order, u8 0–255. */
  | { kind: 'phases'; masks: Uint8Array[][] }
  /** The end-diastolic phase alone, as a label map (1…n in MASK_CHANNELS order). */
  | { kind: 'ed'; labels: Volume };

/** How far off a voxel centre a frame's corner may lie, voxels. */
export const SEG_GRID_TOLERANCE = 0.05;
/** Attributes whose dimension orders a SEG's frames in time. */
const TEMPORAL_POINTERS = [tag(0x0020, 0x9128), tag(0x0020, 0x9153), tag(0x0018, 0x1060)];

type Fail = (p: string) => never;

function checkSource(seg: Segmentation, mr: SourceSeries | null, fail: Fail, warnings: string[]) {
  if (!mr) {
    warnings.push(
      `the SEG ${seg.name} is placed by its plane positions alone: the MR was not read from DICOM, so its study and Frame of Reference cannot be compared`,
    );
    return;
  }
  if (seg.studyInstanceUid !== mr.studyInstanceUid)
    fail(
      `a SEG of another study: its StudyInstanceUID is ${seg.studyInstanceUid ?? 'missing'}, the MR's ${mr.studyInstanceUid}`,
    );
  if (!mr.frameOfReferenceUid)
    warnings.push(
      `the MR series has no single Frame of Reference UID: the SEG ${seg.name} is placed by its plane positions alone`,
    );
  else if (seg.frameOfReferenceUid !== mr.frameOfReferenceUid)
    fail(
      `a SEG of another frame of reference: its FrameOfReferenceUID is ${seg.frameOfReferenceUid ?? 'missing'}, the MR's ${mr.frameOfReferenceUid}`,
    );
}

/** Segment number → channel index; the segments no mask holds named in a warning. */
function channelsOf(seg: Segmentation, fail: Fail, warnings: string[]): Map<number, number> {
  const out = new Map<number, number>();
  const unknown: string[] = [];
  for (const s of seg.segments) {
    const c = MASK_CHANNELS.findIndex((x) => x.id === s.channel);
    if (c >= 0) out.set(s.number, c);
    else
      unknown.push(
        `${s.number} “${s.label || s.type.meaning}” (${s.type.scheme} ${s.type.value} ${s.type.meaning})`,
      );
  }
  const masks = MASK_CHANNELS.map((c) => c.name).join(', ');
  if (!out.size)
    fail(`none of its segments is a structure the masks hold (${masks}): ${unknown.join('; ')}`);
  if (unknown.length)
    warnings.push(
      `SEG ${seg.name}: segment(s) no mask holds (${masks}), left out: ${unknown.join('; ')}`,
    );
  return out;
}

/** The MR slice a frame lies on, checked at three corners. */
function sliceOf(f: SegFrame, mr: MrTarget, inverse: number[], fail: Fail) {
  const [nx, ny, nz] = mr.grid.dims;
  const o = f.orientation,
    [rowStep, colStep] = f.pixelSpacing as [number, number];
  const world = (c: number, r: number) =>
    [0, 1, 2].map((a) => f.position[a]! + c * colStep * o[a]! + r * rowStep * o[3 + a]!);
  const at = (c: number, r: number) =>
    transformPoint(inverse, world(c, r) as [number, number, number]);
  const [, , kf] = at(0, 0);
  const k = Math.round(kf);
  const where = `frame ${f.index + 1} (segment ${f.segment}, at ${f.position.map((v) => v.toFixed(2)).join(', ')} mm)`;
  if (k < 0 || k >= nz)
    fail(`${where} lies outside the MR's ${nz} slices (at slice ${kf.toFixed(2)})`);
  for (const [c, r] of [
    [0, 0],
    [nx - 1, 0],
    [0, ny - 1],
  ] as const) {
    const p = at(c, r);
    const off = Math.max(Math.abs(p[0] - c), Math.abs(p[1] - r), Math.abs(p[2] - k));
    if (off > SEG_GRID_TOLERANCE)
      fail(
        `${where} is not on the MR grid: its pixel (${c}, ${r}) lies ${off.toFixed(2)} voxel from the MR's (slice ${k}; ${SEG_GRID_TOLERANCE} allowed)`,
      );
  }
  return k;
}

/** Each frame's phase key: its temporal dimension's index, else its temporal index or delay. */
function phaseKey(seg: Segmentation, f: SegFrame): number {
  const d = seg.dimensions.findIndex((p) => TEMPORAL_POINTERS.includes(p));
  const v = d >= 0 ? f.dimensionValues[d] : undefined;
  if (v !== undefined && Number.isFinite(v)) return v;
  if (Number.isFinite(f.temporalIndex)) return f.temporalIndex;
  return Number.isFinite(f.triggerMs) ? f.triggerMs : 0;
}

/** Frame → MR phase: every phase (in order), or the one SEG phase as the end-diastolic one. */
function phasesOf(seg: Segmentation, mr: MrTarget, fail: Fail, warnings: string[]) {
  const keys = seg.frames.map((f) => phaseKey(seg, f));
  const distinct = [...new Set(keys)].sort((a, b) => a - b);
  const n = mr.delaysMs.length;
  if (distinct.length !== 1 && distinct.length !== n)
    fail(
      `it holds ${distinct.length} phases, the MR ${n}: a SEG of every MR phase, or of the end-diastolic phase alone, is read`,
    );
  const phase = keys.map((k) => (distinct.length === 1 ? mr.ed : distinct.indexOf(k)));
  const rr = Math.max(...mr.delaysMs, 1);
  const off = seg.frames.find(
    (f, i) =>
      Number.isFinite(f.triggerMs) && Math.abs(f.triggerMs - mr.delaysMs[phase[i]!]!) > 0.02 * rr,
  );
  if (off)
    warnings.push(
      `SEG ${seg.name}: frame ${off.index + 1}'s trigger delay ${off.triggerMs.toFixed(1)} ms is not its MR phase's (${mr.delaysMs[phase[off.index]!]!.toFixed(1)} ms): its phases are taken in order`,
    );
  return { phase, every: distinct.length === n };
}

/** The SEG's masks on the MR grid, or its end-diastolic label map (readSegmentation read it). */
export async function segLabels(
  seg: Segmentation,
  mr: MrTarget,
  warnings: string[],
): Promise<SegLabels> {
  const fail: Fail = (p) => {
    throw new ImportError('read labels', seg.name, p);
  };
  checkSource(seg, mr.source, fail, warnings);
  const [nx, ny, nz] = mr.grid.dims;
  if (seg.columns !== nx || seg.rows !== ny)
    fail(`its frames are ${seg.columns}×${seg.rows} pixels, the MR's slices ${nx}×${ny}`);
  const channel = channelsOf(seg, fail, warnings);
  const inverse = invertAffine(mr.grid.voxelToWorld);
  const slices = seg.frames.map((f) => sliceOf(f, mr, inverse, fail));
  const { phase, every } = phasesOf(seg, mr, fail, warnings);
  const frame = await seg.readFrames();
  const per = nx * ny;
  const masks = (every ? mr.delaysMs : [0]).map(() =>
    MASK_CHANNELS.map(() => new Uint8Array(per * nz)),
  );
  // Each frame into its phase's mask at its slice; two segments of one mask: the larger value.
  seg.frames.forEach((f, i) => {
    const c = channel.get(f.segment);
    if (c === undefined) return;
    const at = slices[i]! * per;
    const into = masks[every ? phase[i]! : 0]![c]!.subarray(at, at + per);
    frame(i).forEach((v, j) => {
      if (v > into[j]!) into[j] = v;
    });
  });
  if (every) return { kind: 'phases', masks };
  if (seg.type === 'FRACTIONAL')
    warnings.push(
      `SEG ${seg.name}: one phase, FRACTIONAL: its masks are thresholded at 50 % into the end-diastolic label map`,
    );
  return { kind: 'ed', labels: labelMap(masks[0]!, mr, warnings, seg.name) };
}

/** Masks (0–255) as one label map: a voxel in several masks takes the last (warned). */
function labelMap(masks: Uint8Array[], mr: MrTarget, warnings: string[], name: string): Volume {
  const data = new Uint8Array(masks[0]!.length);
  let overlap = 0;
  masks.forEach((m, c) =>
    m.forEach((v, i) => {
      if (v < 128) return;
      if (data[i]) overlap++;
      data[i] = MASK_CHANNELS[c]!.label;
    }),
  );
  if (overlap)
    warnings.push(
      `SEG ${name}: ${overlap} voxels in two masks: each takes the later one in the label map`,
    );
  return { ...mr.grid, data };
}
