/**
 * A study from a PACS into a package (issue 32, the command line's half): the study's series
 * listed (QIDO-RS), the MR cine and the ultrasound chosen — as given, or as the file import
 * would (one MR series; one US series where present), else the list and a request for
 * `--series`; a SEG series, as the labels, where `--series` names it — each retrieved (WADO-RS)
 * into its resumable store (nodeInstanceStore.ts), then handed to the same importer as the
 * files of a folder (`importStudy`), from memory, their headers already parsed as they
 * arrived. A retrieve that breaks keeps the instances that arrived whole and says where: the
 * same command then asks only for the rest. Once the package is written, or the importer has
 * refused the series, nothing is kept. The package is written atomically, so a failure at any
 * point leaves nothing at `out`.
 */
import { dirSink } from '../studyFs.ts';
import {
  DicomWebError,
  redactUrl,
  searchSeries,
  type DicomWebServer,
  type SeriesHit,
} from './dicomweb.ts';
import { retrieveMissing } from './dicomwebResume.ts';
import type { ImportFile } from './io.ts';
import { diskInstanceStore, instanceFolder, type DiskInstanceStore } from './nodeInstanceStore.ts';
import { nodeBackend, nodeFile } from './nodeIo.ts';
import type { ImportOptions } from './nodeImport.ts';
import { chooseSeries } from './seriesChoice.ts';
import { importStudy, type ImportInput, type ImportReport, type Progress } from './pipeline.ts';
import { ImportError } from './volume.ts';

export interface DicomWebImportOptions extends Omit<ImportOptions, 'mr' | 'us' | 'series'> {
  server: DicomWebServer;
  study: string;
  /** SeriesInstanceUIDs to import (their modality says which is the MR and which the US). */
  series?: string[];
  /** Where the resumable retrieve keeps instances between tries (the system's temporary folder). */
  keepIn?: string;
}

type Role = 'mr' | 'us' | 'labels';
/** How the series of a role are named in progress and messages. */
const ROLE_NAME: Record<Role, string> = { mr: 'MR', us: 'US', labels: 'SEG' };

export interface DicomWebImportReport extends ImportReport {
  /** The series retrieved, by role; `resumedFrom`: the instances an earlier try had kept. */
  retrieved: { role: Role; series: SeriesHit; bytes: number; resumedFrom: number }[];
}

/** The series choice is portable (the app's series browser makes the same one). */
export { chooseSeries };

/** Share of the progress bar the retrieve takes (loopback Sunnybrook: ~1 s of ~5 s). */
const RETRIEVE_WEIGHT = 0.3;

/**
 * One series retrieved into its resumable store (nodeInstanceStore.ts): the whole series in
 * one WADO-RS answer, or, where an earlier run kept some, only the rest. The importer's files.
 */
async function retrieveInto(
  o: DicomWebImportOptions,
  s: SeriesHit,
  store: DiskInstanceStore,
  onProgress: (fraction: number) => void,
): Promise<{ files: ImportFile[]; bytes: number }> {
  let bytes = 0;
  const r = await retrieveMissing(o.server, o.study, s.seriesInstanceUid, store, {
    expected: s.instances,
    onProgress: (p) => {
      bytes = p.bytes;
      onProgress(p.of ? Math.min(1, p.held / p.of) : 0);
    },
  });
  return { files: await store.files(r.instances), bytes };
}

/** The one SEG object a retrieved label series holds (a SEG is one instance: the masks' file). */
function oneSeg(server: string, s: SeriesHit, files: ImportFile[]): ImportFile {
  if (files.length !== 1)
    throw new DicomWebError(
      server,
      `SEG series ${s.seriesInstanceUid}`,
      `it holds ${files.length} instances: one SEG object of the study's masks is read`,
    );
  return files[0]!;
}

/**
 * Import a study's series from a DICOMweb server into a package at `out`. Throws
 * DicomWebError (server, series, cause) for what the server does, ImportError for what the
 * importer refuses; nothing is left at `out` then, nor in the temporary folder.
 */
export async function importFromDicomWeb(
  opt: DicomWebImportOptions,
): Promise<DicomWebImportReport> {
  const { server, study, series, onProgress, keepIn, out, labels: labelsPath, ...rest } = opt;
  const name = redactUrl(server.url);
  const report = (step: string, fraction: number) => onProgress?.({ step, fraction });
  report('search series', 0);
  const all = await searchSeries(server, study);
  const chosen = chooseSeries(name, study, all, series);
  if (chosen.labels && labelsPath)
    throw new DicomWebError(name, `study ${study}`, 'give --labels or a SEG series, not both');
  const roles = [
    { role: 'mr' as const, series: chosen.mr },
    ...(chosen.us ? [{ role: 'us' as const, series: chosen.us }] : []),
    ...(chosen.labels ? [{ role: 'labels' as const, series: chosen.labels }] : []),
  ];
  const stores = roles.map((r) =>
    diskInstanceStore(instanceFolder(server.url, study, r.series.seriesInstanceUid, keepIn)),
  );
  const retrieved: DicomWebImportReport['retrieved'] = [];
  const files: ImportFile[][] = [];
  try {
    const total = roles.reduce((a, r) => a + (r.series.instances ?? 1), 0);
    let before = 0;
    for (const [i, r] of roles.entries()) {
      const step = `retrieve ${ROLE_NAME[r.role]}`;
      const share = (r.series.instances ?? 1) / total;
      const got = await retrieveInto(opt, r.series, stores[i]!, (f) =>
        report(step, RETRIEVE_WEIGHT * (before + share * f)),
      );
      before += share;
      files.push(got.files);
      retrieved.push({ ...r, bytes: got.bytes, resumedFrom: stores[i]!.resumedFrom });
    }
  } catch (e) {
    // What arrived whole stays for the next try of the same command; the message says where.
    const written = await Promise.all(
      stores.map((x) =>
        x.settled().then(
          () => true,
          () => false,
        ),
      ),
    );
    const held = stores.reduce((a, x) => a + x.size, 0);
    if (!(e instanceof DicomWebError) || !held || written.includes(false)) {
      for (const x of stores) x.remove();
      throw e;
    }
    throw new DicomWebError(
      e.server,
      e.what,
      `${e.problem}; the ${held} instance(s) that arrived whole are kept in ${stores
        .filter((x) => x.size)
        .map((x) => x.dir)
        .join(', ')} (readable by you only): run the same command again to retrieve only the rest`,
      e.status,
    );
  }
  const filesOf = (role: Role) => files[roles.findIndex((x) => x.role === role)];
  const us = filesOf('us');
  const labels = filesOf('labels');
  try {
    const input: ImportInput = {
      ...rest,
      mr: files[0]!,
      mrDicomFolder: `MR series ${chosen.mr.seriesInstanceUid}`,
      ...(us ? { us } : {}),
      ...(labels ? { labels: oneSeg(name, chosen.labels!, labels) } : {}),
      ...(labelsPath ? { labels: await nodeFile(labelsPath) } : {}),
      onProgress: (p: Progress) =>
        report(p.step, RETRIEVE_WEIGHT + (1 - RETRIEVE_WEIGHT) * p.fraction),
    };
    const r = await importStudy(input, dirSink(out), nodeBackend).catch((e: unknown) => {
      // The importer names an instance's file; the user needs the server and the series.
      if (!(e instanceof ImportError)) throw e;
      throw new DicomWebError(
        name,
        roles.map((x) => `${ROLE_NAME[x.role]} series ${x.series.seriesInstanceUid}`).join(', '),
        `import failed at "${e.step}"${e.file ? ` in instance ${e.file}` : ''}: ${e.problem}`,
      );
    });
    return { ...r, retrieved };
  } finally {
    // Imported, or refused by the importer (retrieving again would not help): nothing kept.
    for (const x of stores) x.remove();
  }
}
