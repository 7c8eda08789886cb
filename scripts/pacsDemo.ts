/**
 * npm run pacs:demo: a local PACS to try Open from PACS and `npm run import -- --dicomweb`
 * against (issue 32). Debian's Orthanc with its DICOMweb plugin (scripts/orthanc.ts: temporary
 * storage, loopback, a free port or `--port N`), seeded (scripts/pacsSeed.ts) with the demo
 * phantom as its scanners would send it, one study of a made-up patient: the MR as a DICOM cine
 * (preprocess/studyCine.ts: one classic MR file per slice and phase, the grid's geometry,
 * trigger times from the phase times) and the 3D ultrasound as one Enhanced US Volume
 * (preprocess/studyUltrasound.ts: its own grid and frame of reference — misregistered, as the
 * phantom's is, for the import to register — every volume's trigger delay, the 8-bit voxels);
 * and, where present, the Sunnybrook cine of ../shared/data (`SUNNYBROOK_DICOM` to point
 * elsewhere). Prints the DICOMweb URL and the `npm start -- --pacs` line, and stays up until
 * Ctrl+C, which removes its storage.
 *   npm run pacs:demo -- [--port N]
 */
import { existsSync, mkdtempSync, rmSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join } from 'node:path';
import { openStudy } from '../app/shared/study/reader.ts';
import { parseFlags, fail } from '../preprocess/cli/args.ts';
import { STUDY_UID } from '../preprocess/dicomWriter.ts';
import { dirSource } from '../preprocess/studyFs.ts';
import { ensureDemoStudy } from './demoStudy.ts';
import { dicomFiles, orthancMissing, startOrthanc } from './orthanc.ts';
import { PHANTOM_MR, seedStudy } from './pacsSeed.ts';

const SUNNYBROOK = process.env.SUNNYBROOK_DICOM ?? '../shared/data/sunnybrook/SCD0000101/dicom';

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
let seeded = { mr: 0, us: 0 };
try {
  log('the demo phantom:');
  seeded = await seedStudy(pacs, await openStudy(dirSource(demo)), join(work, 'phantom'), (s) =>
    log(`  ${s}`),
  );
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
    `Orthanc (DICOMweb) at ${pacs.dicomWeb}`,
    `  ${PHANTOM_MR.patientName}: study ${STUDY_UID}, the phantom's MR cine (series 1, ${seeded.mr} instances) and 3D ultrasound (series 2, ${seeded.us} Enhanced US Volume instance)`,
    ...(existsSync(SUNNYBROOK) ? ['  SCD0000101: the Sunnybrook MR cine'] : []),
    `The app with it:      npm start -- --web --pacs ${pacs.dicomWeb}   (then Open from PACS, Search)`,
    `The command line:     npm run import -- --dicomweb ${pacs.dicomWeb} --patient-name 'PHANTOM*'`,
    `  and the phantom:    npm run import -- --dicomweb ${pacs.dicomWeb} --study ${STUDY_UID} --out <dir>`,
    'Press Ctrl+C to stop (its storage is removed).',
    '',
  ].join('\n'),
);
