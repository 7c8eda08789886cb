/**
 * A study package as an import from a real PACS gives it, for the export's tests (Node and the
 * app's Send Plan to PACS…): the small phantom's MR written as a DICOM cine with a patient's
 * name and ID (preprocess/studyCine.ts), seeded into Orthanc and imported back over DICOMweb —
 * so the package gets the `source` block of a real import, checked to be on the phantom's own
 * grid — and the phantom's masks and defect (a cine alone has none), in a copy of the phantom
 * with that source block. The same without the import (`phantomAsCine`: the block the import
 * writes, computed), where the PACS is seeded later or not at all. And an object read back from
 * Orthanc by its own REST API, not our DICOMweb client.
 */
import { cpSync, readFileSync, writeFileSync } from 'node:fs';
import { join } from 'node:path';
import { expect } from 'vitest';
import { openStudy, type Study } from '../../app/shared/study/reader.ts';
import type { StudySource } from '../../app/shared/study/schema.ts';
import { SMALL_PHANTOM } from '../../preprocess/import/exportPhantom.ts';
import { importFromDicomWeb } from '../../preprocess/import/nodeDicomweb.ts';
import { dirSource } from '../../preprocess/studyFs.ts';
import { ensurePhantomStudy } from '../../scripts/demoStudy.ts';
import type { OrthancProcess } from './orthanc.ts';
import { cineInstanceUid, writeStudyCine, type CineTags } from './studyCine.ts';

const PATIENT = { name: 'ROE^RICHARD', id: 'PID-0815' } as const;
/**
 * What the PACS holds: the study the cine's files name (dicomWriter.ts writes every cine into
 * it), the made-up patient it holds them under (the package never holds them), the cine series.
 */
export const PACS_PHANTOM: { studyUid: string; patient: typeof PATIENT; cine: CineTags } = {
  studyUid: '1.2.826.0.1.3680043.9.7777.1',
  patient: PATIENT,
  cine: {
    seriesUid: '1.2.826.0.1.3680043.9.7777.1.3',
    seriesNumber: 3,
    frameOfReferenceUid: '1.2.826.0.1.3680043.9.7777.1.0.3',
    patientName: PATIENT.name,
    patientId: PATIENT.id,
  },
};

/**
 * Seed `pacs` with the small phantom's cine (PACS_PHANTOM), import it back into `work`/imported,
 * and write the phantom with the import's source block to `out`. `plain` is the phantom as
 * written.
 */
export async function phantomFromPacs(
  pacs: OrthancProcess,
  o: { work: string; out: string },
): Promise<{ plain: Study; study: Study; imported: string }> {
  const phantom = await ensurePhantomStudy('small', SMALL_PHANTOM, false);
  const plain = await openStudy(dirSource(phantom));
  const cine = await writeStudyCine(plain, join(o.work, 'cine'), PACS_PHANTOM.cine);
  expect(await pacs.seed(cine)).toBe(cine.length);
  const imported = join(o.work, 'imported');
  const u = pacs.user;
  const server = {
    url: pacs.dicomWeb,
    ...(u ? { credentials: { user: u.name, password: u.password } } : {}),
  };
  await importFromDicomWeb({ server, study: PACS_PHANTOM.studyUid, out: imported, label: 'cine' });
  const { manifest } = await openStudy(dirSource(imported));
  // The cine is the phantom's grid: the import reads it back to a micrometre.
  const grid = (s: typeof manifest) => s.grids[s.modalities.mr!.grid]!.voxelToWorld;
  grid(manifest).forEach((v, i) => expect(v).toBeCloseTo(grid(plain.manifest)[i]!, 4));
  return { plain, study: await withSource(phantom, o.out, manifest.source!), imported };
}

/** The phantom package `phantom` copied to `out` with `source` as its source block; opened. */
async function withSource(phantom: string, out: string, source: StudySource): Promise<Study> {
  cpSync(phantom, out, { recursive: true });
  const m = JSON.parse(readFileSync(join(out, 'manifest.json'), 'utf8')) as object;
  writeFileSync(join(out, 'manifest.json'), JSON.stringify({ ...m, source }, null, 1));
  return openStudy(dirSource(out));
}

/**
 * The small phantom's cine written with `tags` into `work`/cine (not seeded), and the phantom
 * with the source block an import of that cine writes — computed, not imported
 * (dicomRoundTrip.test.ts's `--labels` import checks it is the import's) — at `out`.
 */
export async function phantomAsCine(o: {
  work: string;
  out: string;
  tags: CineTags;
}): Promise<{ plain: Study; study: Study; cine: string[] }> {
  const phantom = await ensurePhantomStudy('small', SMALL_PHANTOM, false);
  const plain = await openStudy(dirSource(phantom));
  const cine = await writeStudyCine(plain, join(o.work, 'cine'), o.tags);
  const phases = plain.manifest.modalities.mr!.phaseTimes.length;
  const n = plain.manifest.grids.mr!.dims[2] * phases;
  const sops = Array.from({ length: n }, (_, i) =>
    cineInstanceUid(o.tags, phases, Math.floor(i / phases), i % phases),
  );
  const source: StudySource = {
    series: [
      {
        role: 'mr',
        studyInstanceUid: PACS_PHANTOM.studyUid,
        seriesInstanceUid: o.tags.seriesUid,
        frameOfReferenceUid: o.tags.frameOfReferenceUid,
        sopInstanceUids: sops.sort(),
      },
    ],
  };
  return { plain, study: await withSource(phantom, o.out, source), cine };
}

/** A series' Part 10 files as Orthanc stores them, found by its Series Instance UID (REST API). */
export async function orthancSeriesFiles(
  pacs: OrthancProcess,
  seriesInstanceUid: string,
): Promise<Uint8Array[]> {
  const u = pacs.user;
  const headers: Record<string, string> = u
    ? { authorization: `Basic ${Buffer.from(`${u.name}:${u.password}`).toString('base64')}` }
    : {};
  const get = async (path: string, init: RequestInit = {}) => {
    const r = await fetch(`${pacs.url}${path}`, {
      ...init,
      headers: { ...headers, ...init.headers },
    });
    expect(r.status, path).toBe(200);
    return r;
  };
  const found = await get('/tools/find', {
    method: 'POST',
    headers: { 'content-type': 'application/json' },
    body: JSON.stringify({ Level: 'Series', Query: { SeriesInstanceUID: seriesInstanceUid } }),
  });
  const ids = (await found.json()) as string[];
  expect(ids, `Orthanc holds series ${seriesInstanceUid}`).toHaveLength(1);
  const series = (await (await get(`/series/${ids[0]}`)).json()) as { Instances: string[] };
  return Promise.all(
    series.Instances.map(
      async (id) => new Uint8Array(await (await get(`/instances/${id}/file`)).arrayBuffer()),
    ),
  );
}
