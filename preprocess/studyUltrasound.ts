/**
 * A study package's 3D ultrasound written back as the DICOM an echo system sends: one Enhanced
 * US Volume Storage instance (PS3.3 A.59; dicomWriter.ts's elements), every volume's planes as
 * its frames, in the cine's study (studyCine.ts) but a series and frame of reference of its own —
 * the ultrasound is not in the MR's frame (the phantom's is misregistered on purpose; the
 * importer registers it by mutual information). Per frame: Plane Position (Volume), Frame
 * Content (temporal index, in-stack position), Temporal Position (time offset) and Cardiac
 * Synchronization (the nominal trigger delay: phase time × R-R), so the importer
 * (import/dicomUltrasound.ts) reads each volume's time from the R wave back, not only from the
 * first volume; Plane Orientation (Volume) and Pixel Measures shared. The voxels are the
 * package's 8 bits as they are. `npm run pacs:demo` seeds Orthanc with the demo's (with the
 * cine: scripts/pacsSeed.ts); the importer's tests read it from disk and over DICOMweb.
 */
import { cross, dot, norm, type V3 } from '../app/shared/math/vec3.ts';
import type { Study } from '../app/shared/study/reader.ts';
import type { CineTags } from './studyCine.ts';
import {
  ds,
  fd,
  pixelData,
  pixelTags,
  seq,
  str,
  ul,
  STUDY_UID,
  writePart10,
} from './dicomWriter.ts';

const ENHANCED_US = '1.2.840.10008.5.1.4.1.1.6.2';
/** Where no tags are given (the importer's tests): series 3, no patient, no frame of reference. */
const UNTAGGED_SERIES = 3;

export interface EnhancedUsVolume {
  dims: readonly [number, number, number];
  /** Row-major 4×4 with orthogonal columns (else refused): the package's grid, in DICOM's LPS. */
  voxelToWorld: readonly number[];
  /** Each volume's time from the R wave, ms (its count is the number of volumes). */
  timesMs: readonly number[];
  /**
   * Whether the trigger delays are written (the default): false writes the time offsets only,
   * as a system that records no trigger does, so the importer times volumes from the first.
   */
  trigger?: boolean;
  heartRateBpm?: number;
  /** Volume after volume, each plane after plane, each row after row. */
  pixels: Uint8Array;
}

/** The SOP Instance UID of the file written with `tags` (dicomWriter.ts's scheme, instance 1). */
export const ultrasoundInstanceUid = (tags?: Pick<CineTags, 'seriesNumber'>) =>
  `1.2.826.0.1.3680043.9.7777.${tags?.seriesNumber ?? UNTAGGED_SERIES}.1`;

/** Write one Enhanced US Volume file at `path`; `tags` add the series, frame and patient tags. */
export function writeEnhancedUs(path: string, o: EnhancedUsVolume, tags?: CineTags): void {
  const [nx, ny, nz] = o.dims;
  const volumes = o.timesMs.length;
  if (o.pixels.length !== nx * ny * nz * volumes)
    throw new Error(
      `${o.pixels.length} voxels for ${volumes} volumes of ${nx}×${ny}×${nz}: not whole volumes`,
    );
  const series = tags?.seriesNumber ?? UNTAGGED_SERIES;
  const uid = ultrasoundInstanceUid(tags);
  const m = o.voxelToWorld;
  const col = (i: number): V3 => [m[i]!, m[4 + i]!, m[8 + i]!];
  const [u, v, w] = [col(0), col(1), col(2)];
  const [sx, sy, sz] = [norm(u), norm(v), norm(w)];
  // Planes stack along their normal (the importer places them so): a sheared grid cannot be
  // written. A left-handed one can, and reads back the same world with its k axis reversed.
  if (!(Math.abs(Math.abs(dot(cross(u, v), w)) / (sx * sy * sz) - 1) < 1e-9))
    throw new Error('the grid is not orthogonal: its planes would not stack along their normal');
  const perFrame: Buffer[][] = [];
  for (let j = 0; j < volumes; j++)
    for (let z = 0; z < nz; z++)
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
        seq(0x0020, 0x9111, [[ul(0x0020, 0x9128, j + 1), ul(0x0020, 0x9057, z + 1)]]),
        seq(0x0020, 0x9310, [[fd(0x0020, 0x930d, [o.timesMs[j]! / 1000])]]),
        ...(o.trigger === false
          ? []
          : [seq(0x0018, 0x9118, [[fd(0x0020, 0x9153, [o.timesMs[j]!])]])]),
      ]);
  writePart10(path, ENHANCED_US, uid, [
    str(0x0008, 0x0016, 'UI', ENHANCED_US),
    str(0x0008, 0x0018, 'UI', uid),
    str(0x0008, 0x0060, 'CS', 'US'),
    ...(tags ? [str(0x0008, 0x103e, 'LO', '3D echo (phantom)')] : []),
    ...(tags
      ? [str(0x0010, 0x0010, 'PN', tags.patientName), str(0x0010, 0x0020, 'LO', tags.patientId)]
      : []),
    ...(o.heartRateBpm !== undefined ? [str(0x0018, 0x1088, 'IS', String(o.heartRateBpm))] : []),
    str(0x0020, 0x000d, 'UI', STUDY_UID),
    str(0x0020, 0x000e, 'UI', tags?.seriesUid ?? `${STUDY_UID}.${series}`),
    str(0x0020, 0x0011, 'IS', String(series)),
    str(0x0020, 0x0013, 'IS', '1'),
    ...(tags ? [str(0x0020, 0x0052, 'UI', tags.frameOfReferenceUid)] : []),
    ...pixelTags(ny, nx, volumes * nz, 8),
    seq(0x5200, 0x9229, [
      [
        seq(0x0020, 0x930f, [
          [fd(0x0020, 0x9302, [...u.map((x) => x / sx), ...v.map((x) => x / sy)])],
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
 * Write the study's ultrasound (its grid, phase times as trigger delays at its heart rate, every
 * phase's voxels) as one Enhanced US Volume file at `path`.
 */
export async function writeStudyUltrasound(study: Study, path: string, tags: CineTags) {
  const m = study.manifest;
  const us = m.modalities.us;
  const channel = m.channels.find((c) => c.modality === 'us' && c.kind === 'intensity');
  if (!us || !channel) throw new Error(`${study.location} has no ultrasound`);
  const grid = m.grids[us.grid]!;
  const per = grid.dims[0] * grid.dims[1] * grid.dims[2];
  const pixels = new Uint8Array(per * us.phaseTimes.length);
  for (let j = 0; j < us.phaseTimes.length; j++)
    pixels.set(await study.loadChunk(channel.id, j), j * per);
  const rrMs = 60_000 / m.heartRateBpm;
  writeEnhancedUs(
    path,
    {
      dims: grid.dims,
      voxelToWorld: grid.voxelToWorld,
      timesMs: us.phaseTimes.map((t) => t * rrMs),
      heartRateBpm: m.heartRateBpm,
      pixels,
    },
    tags,
  );
  return path;
}
