/**
 * npm run export -- --study <dir> [--session <session.atrium.json>] [--author <name>]
 *   (--out <dir> | --dicomweb <URL> [--token T | --user U --password P])
 *
 * The plan out as DICOM (issue 32): `sr.dcm` (TID 1500 measurements per phase, the device, the
 * fit warnings), `seg.dcm` (the chamber masks of every phase) and `report.dcm` (the report's
 * PDF), in new series of the study the package was imported from — written to --out, sent to
 * the PACS with STOW-RS (--dicomweb), or both. The patient and study modules are read back
 * from --dicomweb (the package holds no patient); the report is made as `npm run report` makes
 * it (scripts/headlessReport.ts), after the PACS answered, so a refusal costs no report.
 * Credentials: as `npm run import` takes them (ATRIUM_DICOMWEB_TOKEN, ATRIUM_DICOMWEB_PASSWORD),
 * never printed. Exit 1 with the server (redacted) and the cause when anything fails; a failed
 * STOW keeps the files and says where.
 */
import { resolve } from 'node:path';
import { openStudy } from '../app/shared/study/reader.ts';
import { fail, parseFlags } from '../preprocess/cli/args.ts';
import { dicomWebServer } from '../preprocess/cli/importDicomweb.ts';
import { redactUrl } from '../preprocess/import/dicomweb.ts';
import { exportContext } from '../preprocess/export/exportPlan.ts';
import { exportPlan } from '../preprocess/export/nodeExport.ts';
import { dirSource } from '../preprocess/studyFs.ts';
import { headlessReport, readSessionSnapshot } from './headlessReport.ts';

const { flags } = parseFlags(process.argv.slice(2));
const log = (s: string) => process.stderr.write(`${s}\n`);
const value = (name: string) => {
  const v = flags.get(name);
  return v === undefined || v === 'true' ? undefined : v;
};
const studyDir = value('study');
const out = value('out');
if (!studyDir) fail('--study <package folder> is required');
if (!out && !flags.has('dicomweb'))
  fail('give --out <folder> to write the files, --dicomweb <URL> to send them, or both');
const server = flags.has('dicomweb') ? dicomWebServer(flags) : undefined;
const session = flags.has('session') ? readSessionSnapshot(resolve(value('session') ?? '')) : null;

try {
  const study = await openStudy(dirSource(resolve(studyDir)));
  const { ctx, warnings } = await exportContext(study, server ?? null);
  for (const w of warnings) log(`warning: ${w}`);
  const report = await headlessReport({
    study: resolve(studyDir),
    session,
    author: value('author'),
    log,
  });
  log(report.summary);
  const r = await exportPlan({
    study,
    report: report.input,
    pdf: report.pdf,
    ctx,
    ...(out ? { out } : {}),
    ...(server ? { server } : {}),
  });
  for (const w of r.warnings) log(`warning: ${w}`);
  const sizes = r.files.map((f) => `${f.name} (${(f.bytes.length / 1024).toFixed(0)} KB)`);
  if (r.folder) log(`wrote ${sizes.join(', ')} to ${r.folder}`);
  if (r.sent && server)
    log(
      `sent ${sizes.join(', ')} to ${redactUrl(server.url)} (STOW-RS), study ${ctx.modules.studyInstanceUid}`,
    );
} catch (e) {
  // StowError and DicomWebError name the server (redacted) and the cause; a StudyError the file.
  fail((e as Error).message);
}
