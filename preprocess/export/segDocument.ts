/**
 * The study's chamber masks as a DICOM Segmentation (BINARY): one segment per mask channel
 * (schema/channels.ts; codes in import/dicomCodes.ts; import/dicomSeg.ts reads it back), every MR phase's soft mask thresholded at 50 %
 * (a u8 voxel ≥ 128), one frame per (segment, phase, slice) that holds a voxel, ordered so.
 *
 * Geometry, exactly the package's MR grid: a frame is one k slice (columns along i, rows along
 * j, i fastest as in the chunks), so the shared Plane Orientation is the grid's first two
 * columns normalized, Pixel Spacing their lengths (row spacing = j's, column spacing = i's),
 * and each frame's Image Position the grid's voxel (0, 0, k). The package's world frame is
 * DICOM's patient frame, LPS: the importer reads DICOM (and NIfTI, NRRD, MetaImage) through
 * ITK, whose world is LPS, and keeps the series' own voxel→world; the phantom is built in LPS
 * (docs/study-format.md) — so no axis is flipped here. A grid whose i and j are not orthogonal
 * cannot be a DICOM image and is refused; an oblique k (a sheared stack) is fine, each frame
 * carries its own position.
 *
 * Dimensions: segment number, cardiac trigger delay (Cardiac Synchronization, per frame), image
 * position. Where the source series' instances are known (sourceFrames.ts) each frame's
 * Derivation Image names the MR image it was derived from. Pure.
 */
import type { NaturalDataset } from 'dcmjs';
import { cross, dot, norm, type Vec3 } from '../../app/shared/math/vec3.ts';
import { transformPoint } from '../../app/shared/math/mat4.ts';
import { MASK_CHANNELS } from '../../app/shared/schema/channels.ts';
import type { Grid } from '../../app/shared/study/schema.ts';
import { codeItem, DCM, SCT, SEGMENT_CODES } from '../import/dicomCodes.ts';
import { SEGMENTATION_STORAGE } from '../import/dicomSeg.ts';
import {
  commonModules,
  newUid,
  type ExportContext,
  type SeriesOf,
  type SourceInstance,
} from './dicomDataset.ts';

/** 50 % of a u8 soft mask: 127.5, so a voxel of 128 or more is inside. */
export const MASK_THRESHOLD_U8 = 128;

type MaskId = (typeof MASK_CHANNELS)[number]['id'];

export interface SegInput {
  grid: Grid;
  /** Each MR phase's trigger delay from the R wave, ms. */
  triggerDelaysMs: readonly number[];
  /** The mask channels the study has, in table order. */
  channels: readonly MaskId[];
  /** One channel's u8 voxels at one phase. */
  load(channel: MaskId, phase: number): Promise<Uint8Array>;
  /** `refs[phase][k]`, where known. */
  refs: SourceInstance[][] | null;
  author: string;
}

const ds = (v: number) => String(+v.toFixed(6));

/** Orientation, spacing and slice origins of the grid as DICOM planes. */
export function gridPlanes(grid: Grid) {
  const m = grid.voxelToWorld;
  const col = (c: number): Vec3 => [m[c]!, m[4 + c]!, m[8 + c]!];
  const [u, v, w] = [col(0), col(1), col(2)];
  const [su, sv] = [norm(u), norm(v)];
  if (Math.abs(dot(u, v)) > 1e-4 * su * sv)
    throw new Error('the MR grid is sheared in-plane (its i and j axes are not orthogonal)');
  const normal = cross(u, v);
  const thickness = Math.abs(dot(w, normal)) / norm(normal);
  return {
    orientation: [...u.map((x) => x / su), ...v.map((x) => x / sv)],
    pixelSpacing: [sv, su],
    thickness,
    origin: (k: number) => transformPoint(m, [0, 0, k]),
  };
}

/** The segments' descriptions (one per mask channel the study has). */
function segments(channels: readonly MaskId[]): NaturalDataset[] {
  return channels.map((id, i) => {
    const c = MASK_CHANNELS.find((x) => x.id === id)!;
    const codes = SEGMENT_CODES[id];
    return {
      SegmentNumber: i + 1,
      SegmentLabel: c.name,
      SegmentDescription: `${codes.covers.map((x) => x.meaning).join(' and ')} (one mask)`,
      SegmentAlgorithmType: 'SEMIAUTOMATIC',
      SegmentAlgorithmName: "Atrium study package's soft mask, thresholded at 50 %",
      SegmentedPropertyCategoryCodeSequence: [codeItem(SCT.anatomicalStructure)],
      SegmentedPropertyTypeCodeSequence: [codeItem(codes.type)],
      AnatomicRegionSequence: [codeItem(SCT.heart)],
      PrimaryAnatomicStructureSequence: codes.covers.map(codeItem),
    };
  });
}

/** The three dimensions and their organization. */
function dimensions(): NaturalDataset {
  const uid = newUid();
  const dim = (index: number, group: number, label: string) => ({
    DimensionOrganizationUID: uid,
    DimensionIndexPointer: index,
    FunctionalGroupPointer: group,
    DimensionDescriptionLabel: label,
  });
  return {
    DimensionOrganizationSequence: [{ DimensionOrganizationUID: uid }],
    DimensionIndexSequence: [
      dim(0x0062000b, 0x0062000a, 'Segment number'),
      dim(0x00209153, 0x00189118, 'Cardiac trigger delay'),
      dim(0x00200032, 0x00209113, 'Image position'),
    ],
  };
}

/** One frame's functional groups. */
function frameGroups(
  o: SegInput,
  planes: ReturnType<typeof gridPlanes>,
  segment: number,
  phase: number,
  k: number,
): NaturalDataset {
  const ref = o.refs?.[phase]?.[k];
  return {
    FrameContentSequence: [
      { DimensionIndexValues: [segment, phase + 1, k + 1], TemporalPositionIndex: phase + 1 },
    ],
    PlanePositionSequence: [{ ImagePositionPatient: planes.origin(k).map(ds) }],
    SegmentIdentificationSequence: [{ ReferencedSegmentNumber: segment }],
    CardiacSynchronizationSequence: [
      { NominalCardiacTriggerDelayTime: +o.triggerDelaysMs[phase]!.toFixed(3) },
    ],
    ...(ref
      ? {
          DerivationImageSequence: [
            {
              DerivationCodeSequence: [codeItem(DCM.segmentation)],
              SourceImageSequence: [
                {
                  ReferencedSOPClassUID: ref.classUid,
                  ReferencedSOPInstanceUID: ref.instanceUid,
                  PurposeOfReferenceCodeSequence: [codeItem(DCM.sourceForProcessing)],
                  // Same matrix, same plane (sourceFrames.ts checks both): pixel for pixel.
                  SpatialLocationsPreserved: 'YES',
                },
              ],
            },
          ],
        }
      : {}),
  };
}

/** Bits of frames, packed as DICOM packs 1-bit pixels: LSB first, frames back to back. */
class BitWriter {
  bytes: Uint8Array;
  bits = 0;
  constructor(maxBits: number) {
    this.bytes = new Uint8Array(Math.ceil(maxBits / 8));
  }
  /** Append one slice's voxels ≥ the threshold; false (and nothing kept) if none is. */
  frame(mask: Uint8Array, from: number, count: number): boolean {
    let any = false;
    for (let i = 0; i < count; i++) {
      if (mask[from + i]! >= MASK_THRESHOLD_U8) {
        const b = this.bits + i;
        this.bytes[b >> 3]! |= 1 << (b & 7);
        any = true;
      }
    }
    if (any) this.bits += count;
    return any;
  }
}

/** The Segmentation data set of the study's masks. */
export async function buildSegmentation(
  o: SegInput,
  ctx: ExportContext,
  series: SeriesOf,
  instanceUid: string,
): Promise<NaturalDataset> {
  const planes = gridPlanes(o.grid);
  const [nx, ny, nz] = o.grid.dims;
  const phases = o.triggerDelaysMs.length;
  const bits = new BitWriter(o.channels.length * phases * nz * nx * ny);
  const perFrame: NaturalDataset[] = [];
  for (const [s, id] of o.channels.entries())
    for (let p = 0; p < phases; p++) {
      const mask = await o.load(id, p);
      for (let k = 0; k < nz; k++)
        if (bits.frame(mask, k * nx * ny, nx * ny))
          perFrame.push(frameGroups(o, planes, s + 1, p, k));
    }
  // A Segmentation holds at least one frame: an empty one where every mask is empty.
  if (!perFrame.length) {
    bits.bits = nx * ny;
    perFrame.push(frameGroups(o, planes, 1, 0, 0));
  }
  const source = ctx.source;
  const instances = o.refs?.flat() ?? [];
  return {
    ...commonModules(ctx, series, { classUid: SEGMENTATION_STORAGE, instanceUid }),
    ImageType: ['DERIVED', 'PRIMARY'],
    ContentLabel: 'ATRIUM_MASKS',
    ContentDescription: 'Chamber masks of every MR phase, thresholded at 50 %',
    ContentCreatorName: o.author,
    FrameOfReferenceUID: source?.frameOfReferenceUid ?? newUid(),
    PositionReferenceIndicator: '',
    ReferencedPerformedProcedureStepSequence: [],
    SamplesPerPixel: 1,
    PhotometricInterpretation: 'MONOCHROME2',
    PixelRepresentation: 0,
    BitsAllocated: 1,
    BitsStored: 1,
    HighBit: 0,
    LossyImageCompression: '00',
    SegmentationType: 'BINARY',
    Rows: ny,
    Columns: nx,
    NumberOfFrames: String(perFrame.length),
    SegmentSequence: segments(o.channels),
    ...dimensions(),
    SharedFunctionalGroupsSequence: [
      {
        PlaneOrientationSequence: [{ ImageOrientationPatient: planes.orientation.map(ds) }],
        PixelMeasuresSequence: [
          {
            PixelSpacing: planes.pixelSpacing.map(ds),
            SliceThickness: ds(planes.thickness),
            SpacingBetweenSlices: ds(planes.thickness),
          },
        ],
      },
    ],
    PerFrameFunctionalGroupsSequence: perFrame,
    ...(source && instances.length
      ? {
          ReferencedSeriesSequence: [
            {
              SeriesInstanceUID: source.seriesInstanceUid,
              ReferencedInstanceSequence: instances.map((i) => ({
                ReferencedSOPClassUID: i.classUid,
                ReferencedSOPInstanceUID: i.instanceUid,
              })),
            },
          ],
        }
      : {}),
    PixelData: [bits.bytes.slice(0, Math.ceil(bits.bits / 8)).buffer],
    _vrMap: { PixelData: 'OB' },
  };
}
