/**
 * What `npm run pacs:demo` seeds, through a real Orthanc (issue 32): the phantom written as its
 * scanners would send it (scripts/pacsSeed.ts `seedStudy`, the function the demo calls — here
 * on the small phantom, 4 MR and 3 ultrasound phases, for time): the MR as a classic cine and
 * the 3D ultrasound as one Enhanced US Volume, one study, two series, two frames of reference.
 * Searched (QIDO-RS) as the app's series browser does, pre-chosen (`preselectSeries`: the cine
 * as the MR, the Enhanced US as the ultrasound), then retrieved (WADO-RS) and imported
 * (`importFromDicomWeb`): the package's ultrasound is the source package's — grid to a
 * nanometre, volume count and times from the trigger delays, every voxel (through the
 * importer's window) — and the import's mutual-information registration undoes the phantom's
 * known misregistration to within the 2 mm the Enhanced US import test holds it to
 * (importMultiFrame.test.ts), judged by target registration error on the truth's landmarks.
 */
import { existsSync, readdirSync, readFileSync } from 'node:fs';
import { join } from 'node:path';
import { afterAll, beforeAll, beforeEach, describe, expect, it } from 'vitest';
import type { PhantomTruth } from '../../app/shared/phantom/phantom.ts';
import { openStudy, type Study } from '../../app/shared/study/reader.ts';
import { STUDY_UID } from '../../preprocess/dicomWriter.ts';
import {
  searchSeries,
  searchStudies,
  type DicomWebServer,
} from '../../preprocess/import/dicomweb.ts';
import { SMALL_PHANTOM, tre } from '../../preprocess/import/exportPhantom.ts';
import { percentiles, quantize } from '../../preprocess/import/filters.ts';
import { importFromDicomWeb } from '../../preprocess/import/nodeDicomweb.ts';
import { US_WINDOW_PERCENTILES } from '../../preprocess/import/pipeline.ts';
import { preselectSeries } from '../../preprocess/import/seriesChoice.ts';
import { ultrasoundInstanceUid } from '../../preprocess/studyUltrasound.ts';
import { dirSource } from '../../preprocess/studyFs.ts';
import { truthPathFor } from '../../preprocess/writePhantom.ts';
import { ensurePhantomStudy } from '../../scripts/demoStudy.ts';
import { PHANTOM_MR, PHANTOM_US, seedStudy } from '../../scripts/pacsSeed.ts';
import { tempDir } from '../support/importFixtures.ts';
import { orthancMissing, startOrthanc, type OrthancProcess } from '../support/orthanc.ts';

const missing = orthancMissing();
const { dir, remove } = tempDir();
let pacs: OrthancProcess | null = null;
let source: Study;
let truth: PhantomTruth;
const server = (): DicomWebServer => ({ url: pacs!.dicomWeb });

beforeAll(async () => {
  if (missing) return;
  const phantom = await ensurePhantomStudy('small', SMALL_PHANTOM, false);
  source = await openStudy(dirSource(phantom));
  truth = JSON.parse(readFileSync(truthPathFor(phantom), 'utf8')) as PhantomTruth;
  pacs = await startOrthanc();
  const m = source.manifest;
  const seeded = await seedStudy(pacs, source, join(dir, 'seed'));
  expect(seeded).toEqual({
    mr: m.grids.mr!.dims[2] * m.modalities.mr!.phaseTimes.length,
    us: 1,
  });
}, 120_000);
afterAll(async () => {
  await pacs?.stop();
  remove();
});
beforeEach((ctx) => ctx.skip(!!missing, missing ?? ''));

describe('npm run pacs:demo’s study from a real Orthanc', () => {
  it('one study of two series; the series browser pre-chooses the cine as the MR and the Enhanced US as the ultrasound', async () => {
    const [hit, ...others] = await searchStudies(server(), { patientName: 'PHANTOM*' });
    expect(others).toEqual([]);
    expect(hit).toMatchObject({ studyInstanceUid: STUDY_UID, patientId: PHANTOM_MR.patientId });
    expect([...hit!.modalities].sort()).toEqual(['MR', 'US']);
    const series = await searchSeries(server(), STUDY_UID, { frames: true });
    const m = source.manifest;
    const cine = m.grids.mr!.dims[2] * m.modalities.mr!.phaseTimes.length;
    const planes = m.grids.us!.dims[2] * m.modalities.us!.phaseTimes.length;
    expect(series.sort((a, b) => (a.number ?? 0) - (b.number ?? 0))).toEqual([
      {
        seriesInstanceUid: PHANTOM_MR.seriesUid,
        modality: 'MR',
        number: 1,
        description: 'SA cine (phantom)',
        instances: cine,
        frames: cine,
      },
      {
        seriesInstanceUid: PHANTOM_US.seriesUid,
        modality: 'US',
        number: 2,
        description: '3D echo (phantom)',
        instances: 1,
        frames: planes,
      },
    ]);
    const picked = preselectSeries(series);
    expect(picked.mr?.seriesInstanceUid).toBe(PHANTOM_MR.seriesUid);
    expect(picked.us?.seriesInstanceUid).toBe(PHANTOM_US.seriesUid);
    expect(picked.labels).toBeNull();
  });

  it('retrieve + import: the ultrasound’s grid, times and voxels are the source’s, and it registers within 2 mm', async () => {
    const out = join(dir, 'imported');
    const keepIn = join(dir, 'kept'); // the resumable retrieve's folder: emptied once imported
    const r = await importFromDicomWeb({
      server: server(),
      study: STUDY_UID,
      out,
      label: 'pacs',
      keepIn,
    });
    expect(existsSync(keepIn) ? readdirSync(keepIn) : []).toEqual([]);
    expect(r.retrieved.map((x) => [x.role, x.series.seriesInstanceUid])).toEqual([
      ['mr', PHANTOM_MR.seriesUid],
      ['us', PHANTOM_US.seriesUid],
    ]);
    expect(r.warnings.join(' ')).toMatch(
      /ultrasound volume times from the DICOM \(the cardiac trigger delays\)/,
    );
    const pkg = await openStudy(dirSource(out));
    const [got, want] = [pkg.manifest, source.manifest];
    expect(got.heartRateBpm).toBe(want.heartRateBpm);
    expect(r.mrPhases).toBe(want.modalities.mr!.phaseTimes.length);
    expect(got.grids.mr!.dims).toEqual(want.grids.mr!.dims);

    // The grid: dims, and voxel → world to a nanometre (the source's world is DICOM's LPS).
    const [g, w] = [got.grids[got.modalities.us!.grid]!, want.grids[want.modalities.us!.grid]!];
    expect(g.dims).toEqual(w.dims);
    g.voxelToWorld.forEach((x, i) => expect(Math.abs(x - w.voxelToWorld[i]!)).toBeLessThan(1e-6));
    // The volumes and their times: the trigger delays read back, not re-based on the first.
    const times = want.modalities.us!.phaseTimes;
    expect(r.usPhases).toBe(times.length);
    expect(got.modalities.us!.phaseTimes).toEqual(times.map((t) => expect.closeTo(t, 12)));

    // Every voxel: the source's 8 bits through the importer's window (its percentiles of all
    // volumes), exactly — a voxel moved, lost or changed on the way would show.
    const vols = await Promise.all(
      times.map(async (_, j) => ({
        ...w,
        data: Float32Array.from(await source.loadChunk('us', j)),
      })),
    );
    const [lo, hi] = percentiles(vols, ...US_WINDOW_PERCENTILES);
    for (const [j, v] of vols.entries())
      expect(
        Buffer.from(await pkg.loadChunk('us', j)).equals(Buffer.from(quantize(v, lo, hi))),
        `volume ${j}`,
      ).toBe(true);

    // The phantom's ultrasound is misregistered on purpose; the import's registration finds it.
    const unregistered = tre([1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1], truth).mean;
    expect(unregistered).toBeGreaterThan(5);
    expect(got.registration!.usToMr).toHaveLength(times.length);
    for (const m of got.registration!.usToMr) expect(tre(m, truth).mean).toBeLessThan(2);

    // The source block: the ultrasound's own series and frame of reference; no patient.
    expect(got.source!.series.find((s) => s.role === 'us')).toEqual({
      role: 'us',
      studyInstanceUid: STUDY_UID,
      seriesInstanceUid: PHANTOM_US.seriesUid,
      frameOfReferenceUid: PHANTOM_US.frameOfReferenceUid,
      sopInstanceUids: [ultrasoundInstanceUid(PHANTOM_US)],
    });
    expect(got.source!.series.find((s) => s.role === 'mr')?.frameOfReferenceUid).toBe(
      PHANTOM_MR.frameOfReferenceUid,
    );
    const text = readFileSync(join(out, 'manifest.json'), 'utf8');
    for (const phi of [PHANTOM_MR.patientName, 'PHANTOM^', PHANTOM_MR.patientId])
      expect(text).not.toContain(phi);
  }, 300_000);
});
