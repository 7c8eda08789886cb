/**
 * The import's DICOMweb flags (issue 32):
 *   npm run import -- --dicomweb <URL> --study <StudyInstanceUID> [--series <UID>,…] --out <dir>
 *     (--series may name a SEG series: its masks become the study's, as with --labels seg.dcm)
 *   npm run import -- --dicomweb <base URL> [--patient-name X] [--patient-id X] [--date D]
 *     [--modality M] [--description X]          (the studies found, one a line)
 *   npm run import -- --dicomweb <base URL> --study <UID>   (its series, for --series)
 * Credentials: --token <bearer> (or ATRIUM_DICOMWEB_TOKEN), or --user <name> with --password
 * (or ATRIUM_DICOMWEB_PASSWORD). Never printed: messages name the server without them.
 * A retrieve that breaks (the server, the network, Ctrl+C) keeps the instances that arrived
 * whole in a folder of the system's temporary folder, readable by its owner only, and the
 * message names it: the same command again asks the server for the rest only
 * (nodeInstanceStore.ts). Once the package is written nothing is kept.
 */
import {
  DicomWebError,
  searchSeries,
  searchStudies,
  type Credentials,
  type DicomWebServer,
} from '../import/dicomweb.ts';
import { importFromDicomWeb, type DicomWebImportOptions } from '../import/nodeDicomweb.ts';
import { fail } from './args.ts';

function credentials(flags: Map<string, string>): Credentials | undefined {
  const token = flags.get('token') ?? process.env.ATRIUM_DICOMWEB_TOKEN;
  const user = flags.get('user');
  if (token && user) fail('give --token or --user/--password, not both');
  if (token) return { token };
  if (!user) return undefined;
  const password = flags.get('password') ?? process.env.ATRIUM_DICOMWEB_PASSWORD;
  if (password === undefined) fail('--user needs --password (or ATRIUM_DICOMWEB_PASSWORD)');
  return { user, password };
}

export function dicomWebServer(flags: Map<string, string>): DicomWebServer {
  const url = flags.get('dicomweb');
  if (!url || url === 'true') fail("--dicomweb needs the server's DICOMweb base URL");
  const c = credentials(flags);
  return { url, ...(c ? { credentials: c } : {}) };
}

/** Without --out: list the studies a search finds, or a study's series; then exit. */
export async function listDicomWeb(flags: Map<string, string>): Promise<never> {
  const server = dicomWebServer(flags);
  try {
    const study = flags.get('study');
    if (study) {
      for (const s of await searchSeries(server, study, { frames: true }))
        process.stdout.write(
          `${s.seriesInstanceUid}\t${s.modality}\tseries ${s.number ?? '–'}\t${s.instances ?? '?'} instances, ${s.frames ?? '?'} frames\t${s.description}\n`,
        );
    } else {
      const hits = await searchStudies(server, {
        patientName: flags.get('patient-name'),
        patientId: flags.get('patient-id'),
        studyDate: flags.get('date'),
        modality: flags.get('modality'),
        description: flags.get('description'),
      });
      for (const h of hits)
        process.stdout.write(
          `${h.studyInstanceUid}\t${h.studyDate}\t${h.modalities.join('/')}\t${h.series ?? '?'} series\t${h.patientName} (${h.patientId})\t${h.description}\n`,
        );
      if (!hits.length) process.stdout.write('(no study matches)\n');
    }
    process.exit(0);
  } catch (e) {
    if (e instanceof DicomWebError) fail(e.message);
    throw e;
  }
}

/** With --out: the study's series imported into a package. */
export async function dicomWebImport(
  flags: Map<string, string>,
  common: Omit<DicomWebImportOptions, 'server' | 'study' | 'series'>,
) {
  const server = dicomWebServer(flags);
  const study = flags.get('study');
  if (!study || study === 'true') fail('--dicomweb needs --study <StudyInstanceUID>');
  const series = flags
    .get('series')
    ?.split(',')
    .map((s) => s.trim())
    .filter(Boolean);
  if (series?.some((s) => !/^[0-9.]+$/.test(s)))
    fail('--series with --dicomweb takes SeriesInstanceUIDs, comma-separated');
  return importFromDicomWeb({ ...common, server, study, ...(series ? { series } : {}) });
}
