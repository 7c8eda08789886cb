/**
 * A study from a PACS into a package (issue 32, the command line's half): the study's series
 * listed (QIDO-RS), the MR cine and the ultrasound chosen — as given, or as the file import
 * would (one MR series; one US series where present), else the list and a request for
 * `--series`; a SEG series, as the labels, where `--series` names it — each retrieved (WADO-RS) into a temporary folder as its bytes arrive, then the
 * folders handed to the same importer as files on disk (`runImport`). The temporary folder is
 * removed whatever happens; the package is written atomically, so a failure at any point
 * leaves nothing at `out`.
 */
import { createWriteStream, type WriteStream } from 'node:fs';
import { mkdir, mkdtemp, readdir, rm } from 'node:fs/promises';
import { tmpdir } from 'node:os';
import { join } from 'node:path';
import { once } from 'node:events';
import {
  DicomWebError,
  redactUrl,
  retrieveSeries,
  searchSeries,
  type DicomWebServer,
  type SeriesHit,
} from './dicomweb.ts';
import { runImport, type ImportOptions } from './nodeImport.ts';
import { chooseSeries } from './seriesChoice.ts';
import type { ImportReport, Progress } from './pipeline.ts';
import { ImportError } from './volume.ts';

export interface DicomWebImportOptions extends Omit<ImportOptions, 'mr' | 'us' | 'series'> {
  server: DicomWebServer;
  study: string;
  /** SeriesInstanceUIDs to import (their modality says which is the MR and which the US). */
  series?: string[];
}

type Role = 'mr' | 'us' | 'labels';
/** How the series of a role are named in progress and messages. */
const ROLE_NAME: Record<Role, string> = { mr: 'MR', us: 'US', labels: 'SEG' };

export interface DicomWebImportReport extends ImportReport {
  /** The series retrieved, by role. */
  retrieved: { role: Role; series: SeriesHit; bytes: number }[];
}

/** The series choice is portable (the app's series browser makes the same one). */
export { chooseSeries };

/** Share of the progress bar the retrieve takes (loopback Sunnybrook: ~1 s of ~5 s). */
const RETRIEVE_WEIGHT = 0.3;

/** One series' instances written to `dir` as 00001.dcm, 00002.dcm, … as they arrive. */
async function retrieveTo(
  o: DicomWebImportOptions,
  s: SeriesHit,
  dir: string,
  onProgress: (fraction: number) => void,
): Promise<number> {
  await mkdir(dir, { recursive: true });
  let out: WriteStream | null = null;
  let bytes = 0;
  const close = async () => {
    if (!out) return;
    const w = out;
    out = null;
    w.end();
    await once(w, 'close');
  };
  try {
    await retrieveSeries(
      o.server,
      o.study,
      s.seriesInstanceUid,
      {
        begin(index) {
          out = createWriteStream(join(dir, `${String(index + 1).padStart(5, '0')}.dcm`));
        },
        async data(b) {
          bytes += b.length;
          // Backpressure: wait for the disk when the stream's buffer is full.
          if (!out!.write(b)) await once(out!, 'drain');
        },
        end: close,
      },
      {
        expected: s.instances,
        onProgress: (p) => onProgress(p.of ? Math.min(1, p.instances / p.of) : 0),
      },
    );
  } finally {
    await close();
  }
  return bytes;
}

/** The one SEG object a retrieved label series holds (a SEG is one instance: the masks' file). */
async function oneSeg(server: string, s: SeriesHit, dir: string): Promise<string> {
  const files = await readdir(dir);
  if (files.length !== 1)
    throw new DicomWebError(
      server,
      `SEG series ${s.seriesInstanceUid}`,
      `it holds ${files.length} instances: one SEG object of the study's masks is read`,
    );
  return join(dir, files[0]!);
}

/**
 * Import a study's series from a DICOMweb server into a package at `out`. Throws
 * DicomWebError (server, series, cause) for what the server does, ImportError for what the
 * importer refuses; nothing is left at `out` then, nor in the temporary folder.
 */
export async function importFromDicomWeb(
  opt: DicomWebImportOptions,
): Promise<DicomWebImportReport> {
  const { server, study, series, onProgress, ...rest } = opt;
  const name = redactUrl(server.url);
  const report = (step: string, fraction: number) => onProgress?.({ step, fraction });
  report('search series', 0);
  const all = await searchSeries(server, study);
  const chosen = chooseSeries(name, study, all, series);
  if (chosen.labels && rest.labels)
    throw new DicomWebError(name, `study ${study}`, 'give --labels or a SEG series, not both');
  const roles = [
    { role: 'mr' as const, series: chosen.mr },
    ...(chosen.us ? [{ role: 'us' as const, series: chosen.us }] : []),
    ...(chosen.labels ? [{ role: 'labels' as const, series: chosen.labels }] : []),
  ];
  const tmp = await mkdtemp(join(tmpdir(), 'atrium-dicomweb-'));
  try {
    const retrieved: DicomWebImportReport['retrieved'] = [];
    const total = roles.reduce((a, r) => a + (r.series.instances ?? 1), 0);
    let before = 0;
    for (const r of roles) {
      const step = `retrieve ${ROLE_NAME[r.role]}`;
      const share = (r.series.instances ?? 1) / total;
      const bytes = await retrieveTo(opt, r.series, join(tmp, r.role), (f) =>
        report(step, RETRIEVE_WEIGHT * (before + share * f)),
      );
      before += share;
      retrieved.push({ ...r, bytes });
    }
    const r = await runImport({
      ...rest,
      mr: [join(tmp, 'mr')],
      ...(chosen.us ? { us: [join(tmp, 'us')] } : {}),
      ...(chosen.labels ? { labels: await oneSeg(name, chosen.labels, join(tmp, 'labels')) } : {}),
      onProgress: (p: Progress) =>
        report(p.step, RETRIEVE_WEIGHT + (1 - RETRIEVE_WEIGHT) * p.fraction),
    }).catch((e: unknown) => {
      // The importer names a temporary file; the user needs the server and the series.
      if (!(e instanceof ImportError)) throw e;
      throw new DicomWebError(
        name,
        roles.map((x) => `${ROLE_NAME[x.role]} series ${x.series.seriesInstanceUid}`).join(', '),
        `import failed at "${e.step}"${e.file ? ` in instance ${e.file}` : ''}: ${e.problem}`,
      );
    });
    return { ...r, retrieved };
  } finally {
    await rm(tmp, { recursive: true, force: true });
  }
}
