/**
 * The DICOMweb tests' cine (tests/node/dicomweb.test.ts, tests/e2e/pacs.test.ts): slices × phases
 * of classic MR files 7 mm apart, 160 ms between phases at 75 bpm, with a patient's name and ID
 * (which a package must never carry), in one series of one study. Pixels differ by slice and
 * phase so a wrong order shows.
 */
import { mkdirSync, readdirSync } from 'node:fs';
import { join } from 'node:path';
import { writeDicomSlice } from './dicomWriter.ts';

export const CINE_STUDY = '1.2.826.0.1.3680043.9.7777.1';
export const CINE_SERIES = '1.2.826.0.1.3680043.9.7777.1.1';
export const CINE_PATIENT = { name: 'DOE^JANE', id: 'PID-4711' };

export interface TestCine {
  slices: number;
  phases: number;
  rows: number;
  columns: number;
  pixelSpacing: [number, number];
  /** Slice z's position (mm); the slices' normal from `orientation` (axial by default). */
  position(z: number): [number, number, number];
  orientation?: [number, number, number, number, number, number];
  frameOfReferenceUid?: string;
}

/** Writes the cine into `folder`; its files. */
export function writeTestCine(folder: string, c: TestCine): string[] {
  mkdirSync(folder, { recursive: true });
  for (let z = 0; z < c.slices; z++)
    for (let k = 0; k < c.phases; k++) {
      const n = z * c.phases + k + 1;
      writeDicomSlice(join(folder, `IM-${n}.dcm`), {
        rows: c.rows,
        columns: c.columns,
        position: c.position(z),
        ...(c.orientation ? { orientation: c.orientation } : {}),
        pixelSpacing: c.pixelSpacing,
        sliceThickness: 7,
        triggerTimeMs: k * 160,
        heartRateBpm: 75,
        instance: n,
        seriesUid: CINE_SERIES,
        seriesDescription: 'SA cine',
        patientName: CINE_PATIENT.name,
        patientId: CINE_PATIENT.id,
        ...(c.frameOfReferenceUid ? { frameOfReferenceUid: c.frameOfReferenceUid } : {}),
        pixels: Uint16Array.from(
          { length: c.rows * c.columns },
          (_, i) => 200 + ((i * 7 + 31 * k + 57 * z) % 400),
        ),
      });
    }
  return readdirSync(folder).map((f) => join(folder, f));
}
