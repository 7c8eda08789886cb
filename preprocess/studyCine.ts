/**
 * A study package's MR written back as the DICOM cine a scanner would have sent (one classic
 * MR file per slice and phase, dicomWriter.ts): the grid's geometry as Image
 * Position/Orientation and Pixel Spacing (the package's world is DICOM's LPS), trigger times
 * from the phase times and heart rate, and patient tags. `npm run pacs:demo` seeds Orthanc
 * with the demo's; the DICOM export's test seeds Orthanc with it and imports it back, so a phantom package (which has masks and a defect) gains the
 * `source` block of a real DICOMweb import, on the same grid.
 */
import { mkdirSync } from 'node:fs';
import { join } from 'node:path';
import type { Study } from '../app/shared/study/reader.ts';
import { writeDicomSlice } from './dicomWriter.ts';

export interface CineTags {
  seriesUid: string;
  seriesNumber: number;
  frameOfReferenceUid: string;
  patientName: string;
  patientId: string;
}

/** The instance UID dicomWriter.ts gives slice k of phase p (instance k·phases + p + 1). */
export const cineInstanceUid = (tags: CineTags, phases: number, k: number, p: number) =>
  `1.2.826.0.1.3680043.9.7777.${tags.seriesNumber}.${k * phases + p + 1}`;

/** Write the study's MR as a cine into `folder`; the files written. */
export async function writeStudyCine(study: Study, folder: string, tags: CineTags) {
  const m = study.manifest;
  const mr = m.modalities.mr!;
  const grid = m.grids[mr.grid]!;
  const [nx, ny, nz] = grid.dims;
  const M = grid.voxelToWorld;
  const col = (c: number) => [M[c]!, M[4 + c]!, M[8 + c]!];
  const len = (v: number[]) => Math.hypot(v[0]!, v[1]!, v[2]!);
  const [u, v, w] = [col(0), col(1), col(2)];
  const orientation = [...u.map((x) => x / len(u)), ...v.map((x) => x / len(v))];
  const phases = mr.phaseTimes.length;
  mkdirSync(folder, { recursive: true });
  const files: string[] = [];
  for (let p = 0; p < phases; p++) {
    const voxels = await study.loadChunk('mr', p);
    for (let k = 0; k < nz; k++) {
      const n = k * phases + p + 1;
      const file = join(folder, `IM-${n}.dcm`);
      writeDicomSlice(file, {
        rows: ny,
        columns: nx,
        position: [M[3]! + k * w[0]!, M[7]! + k * w[1]!, M[11]! + k * w[2]!],
        orientation: orientation as [number, number, number, number, number, number],
        pixelSpacing: [len(v), len(u)],
        sliceThickness: len(w),
        triggerTimeMs: (mr.phaseTimes[p]! * 60_000) / m.heartRateBpm,
        heartRateBpm: m.heartRateBpm,
        instance: n,
        seriesUid: tags.seriesUid,
        seriesNumber: tags.seriesNumber,
        seriesDescription: 'SA cine (phantom)',
        patientName: tags.patientName,
        patientId: tags.patientId,
        frameOfReferenceUid: tags.frameOfReferenceUid,
        pixels: Uint16Array.from(voxels.subarray(k * nx * ny, (k + 1) * nx * ny)),
      });
      files.push(file);
    }
  }
  return files;
}
