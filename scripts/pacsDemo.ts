/**
 * npm run pacs:demo: a local PACS to try Open from PACS and `npm run import -- --dicomweb`
 * against (issue 32). Debian's Orthanc with its DICOMweb plugin (scripts/orthanc.ts: temporary
 * storage, loopback, a free port or `--port N`), seeded with the demo phantom's MR as the DICOM
 * cine a scanner would send (preprocess/studyCine.ts: one classic MR file per slice and phase,
 * the grid's geometry, trigger times from the phase times) and, where present, the Sunnybrook
 * cine of ../shared/data (`SUNNYBROOK_DICOM` to point elsewhere). Prints the DICOMweb URL and
 * the `npm start -- --pacs` line, and stays up until Ctrl+C, which removes its storage.
 *   npm run pacs:demo -- [--port N]
 */
import { existsSync, mkdtempSync, rmSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join } from 'node:path';
import { openStudy } from '../app/shared/study/reader.ts';
import { parseFlags, fail } from '../preprocess/cli/args.ts';
import { writeStudyCine } from '../preprocess/studyCine.ts';
import { dirSource } from '../preprocess/studyFs.ts';
import { ensureDemoStudy } from './demoStudy.ts';
import { dicomFiles, orthancMissing, startOrthanc } from './orthanc.ts';

const SUNNYBROOK = process.env.SUNNYBROOK_DICOM ?? '../shared/data/sunnybrook/SCD0000101/dicom';
/** The phantom's tags: a made-up patient (the demo has none), series 1 of the phantom study. */
const PHANTOM = {
  seriesUid: '1.2.826.0.1.3680043.9.7777.1.1',
  seriesNumber: 1,
  frameOfReferenceUid: '1.2.826.0.1.3680043.9.7777.1.0.1',
  patientName: 'PHANTOM^ATRIUM',
  patientId: 'ATRIUM-DEMO',
};

const { flags } = parseFlags(process.argv.slice(2));
const log = (s: string) => process.stderr.write(`${s}\n`);
const missing = orthancMissing();
if (missing) fail(missing);
const port = flags.has('port') ? Number(flags.get('port')) : undefined;
if (port !== undefined && !(Number.isInteger(port) && port > 0 && port < 65536))
  fail('--port needs a TCP port (1–65535)');

const demo = await ensureDemoStudy(log);
const work = mkdtempSync(join(tmpdir(), 'atrium-pacs-demo-'));
const pacs = await startOrthanc(port !== undefined ? { port } : {});
const stop = () =>
  void pacs.stop().then(() => {
    rmSync(work, { recursive: true, force: true });
    process.exit(0);
  });
process.on('SIGINT', stop);
process.on('SIGTERM', stop);
try {
  log('writing the demo phantom’s MR as a DICOM cine…');
  const files = await writeStudyCine(
    await openStudy(dirSource(demo)),
    join(work, 'phantom'),
    PHANTOM,
  );
  log(`seeding Orthanc: the phantom (${files.length} instances)…`);
  await pacs.seed(files);
  rmSync(join(work, 'phantom'), { recursive: true, force: true });
  if (existsSync(SUNNYBROOK)) {
    const sb = dicomFiles(SUNNYBROOK);
    log(`seeding Orthanc: Sunnybrook SCD0000101 (${sb.length} instances)…`);
    await pacs.seed(sb);
  } else log(`(${SUNNYBROOK} is not there: the phantom only; SUNNYBROOK_DICOM to point elsewhere)`);
} catch (e) {
  await pacs.stop();
  rmSync(work, { recursive: true, force: true });
  fail((e as Error).message);
}
process.stdout.write(
  [
    `Orthanc (DICOMweb) at ${pacs.dicomWeb}  — patient PHANTOM^ATRIUM${existsSync(SUNNYBROOK) ? ', and SCD0000101' : ''}`,
    `The app with it:      npm start -- --web --pacs ${pacs.dicomWeb}   (then Open from PACS, Search)`,
    `The command line:     npm run import -- --dicomweb ${pacs.dicomWeb} --patient-name 'PHANTOM*'`,
    'Press Ctrl+C to stop (its storage is removed).',
    '',
  ].join('\n'),
);
