/**
 * What `npm run pacs:demo` puts into its Orthanc, as one function its test calls too
 * (tests/node/pacsDemo.test.ts): a study package written as the DICOM its scanners would have
 * sent — the MR as a classic cine (preprocess/studyCine.ts) and the 3D ultrasound as one
 * Enhanced US Volume (preprocess/studyUltrasound.ts) — in one study of a made-up patient, each
 * series with a frame of reference of its own (the ultrasound is registered at import, not
 * placed in the MR's frame), uploaded and then removed from disk.
 */
import { mkdirSync, rmSync } from 'node:fs';
import { join } from 'node:path';
import type { Study } from '../app/shared/study/reader.ts';
import { writeStudyCine, type CineTags } from '../preprocess/studyCine.ts';
import { writeStudyUltrasound } from '../preprocess/studyUltrasound.ts';
import type { OrthancProcess } from './orthanc.ts';

/** The demo's patient: made up (the phantom has none), as a PACS needs one. */
const PATIENT = { patientName: 'PHANTOM^ATRIUM', patientId: 'ATRIUM-DEMO' };

/** The phantom's MR cine: series 1 of the phantom study. */
export const PHANTOM_MR: CineTags = {
  seriesUid: '1.2.826.0.1.3680043.9.7777.1.1',
  seriesNumber: 1,
  frameOfReferenceUid: '1.2.826.0.1.3680043.9.7777.1.0.1',
  ...PATIENT,
};

/** The phantom's ultrasound: series 2, in a frame of reference of its own. */
export const PHANTOM_US: CineTags = {
  seriesUid: '1.2.826.0.1.3680043.9.7777.1.2',
  seriesNumber: 2,
  frameOfReferenceUid: '1.2.826.0.1.3680043.9.7777.1.0.2',
  ...PATIENT,
};

/**
 * Write `study`'s MR cine and (where it has one) its ultrasound into `folder`, upload them to
 * `pacs` and remove the folder; the instances stored per series.
 */
export async function seedStudy(
  pacs: Pick<OrthancProcess, 'seed'>,
  study: Study,
  folder: string,
  log: (s: string) => void = () => undefined,
): Promise<{ mr: number; us: number }> {
  try {
    log('writing the MR as a DICOM cine…');
    const cine = await writeStudyCine(study, join(folder, 'mr'), PHANTOM_MR);
    log(`seeding Orthanc: the MR cine (${cine.length} instances)…`);
    const mr = await pacs.seed(cine);
    let us = 0;
    if (study.manifest.modalities.us) {
      log('writing the ultrasound as an Enhanced US Volume…');
      mkdirSync(folder, { recursive: true });
      const file = await writeStudyUltrasound(study, join(folder, 'us.dcm'), PHANTOM_US);
      log('seeding Orthanc: the ultrasound (1 instance)…');
      us = await pacs.seed([file]);
    }
    return { mr, us };
  } finally {
    rmSync(folder, { recursive: true, force: true });
  }
}
