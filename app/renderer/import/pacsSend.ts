/**
 * The page's side of Send Plan to PACS… (issue 32, the browser build and the desktop app): the
 * export's portable core, as the command line runs it (scripts/export.ts) — `exportContext` (the
 * study's patient and study modules and the source series' instances read back from the PACS,
 * so a refusal is found early), the report made, `buildPlanExport` (SR, SEG, Encapsulated PDF),
 * one STOW-RS — against the destination the Open from PACS section names (pacsAccess.ts: in the
 * browser the page's DICOMweb to its own origin with this tab's credentials; in the desktop
 * main reads and stores, with the credentials it holds).
 *
 * Nothing is lost: when the PACS cannot be read, the objects are still made (with the study's
 * UID from the package and an empty patient module, and the message says so); when it cannot
 * be read or refuses the STOW, the outcome carries the three files for the user to download.
 */
import type { ReportInput } from '../../shared/plan/reportText.ts';
import type { Study } from '../../shared/study/reader.ts';
import {
  buildPlanExport,
  exportContext,
  type PlanFile,
} from '../../../preprocess/export/exportPlan.ts';
import type { PacsDestination } from './pacsAccess.ts';
import { pacsProblem } from './pacsClient.ts';

export type { PlanFile };

/** What a send came to: the series sent, or why not with the files made (none when none were). */
export type SendOutcome =
  | {
      ok: true;
      /** The server, redacted (no credentials, no query). */
      server: string;
      studyInstanceUid: string;
      files: PlanFile[];
      warnings: string[];
    }
  | { ok: false; problem: string; files: PlanFile[]; warnings: string[] };

/** The failure's words: the cause (naming the server), and where the files are. */
const lost = (e: unknown, files: PlanFile[], note = '') =>
  `${pacsProblem(e)}. Nothing is lost: ${files.map((f) => f.name).join(', ')} are offered below to download${note}.`;

/**
 * Send the open study's plan `to` a PACS. `report` makes the report's input and PDF (after the
 * PACS answered); `onStep` says what is happening. Never throws: a failure is an outcome.
 */
export async function sendPlan(o: {
  study: Study;
  to: PacsDestination;
  report: () => Promise<{ input: ReportInput; pdf: Uint8Array; warnings: string[] }>;
  onStep: (text: string) => void;
}): Promise<SendOutcome> {
  const name = o.to.name;
  const source = o.study.manifest.source?.series.find((s) => s.role === 'mr');
  o.onStep(
    source ? `Reading study ${source.studyInstanceUid} from ${name}…` : `Preparing the plan…`,
  );
  // The PACS unreadable: the objects are made all the same (for the downloads), not sent.
  let unread: unknown = null;
  const { ctx, warnings } = await exportContext(o.study, o.to).catch((e: unknown) => {
    unread = e;
    return exportContext(o.study, null);
  });
  if (unread) warnings.splice(0); // the failure's message says what the files lack
  let files: PlanFile[];
  try {
    o.onStep('Making the plan report (views and PDF)…');
    const report = await o.report();
    warnings.push(...report.warnings);
    o.onStep('Writing the SR, the SEG and the report as DICOM…');
    const built = await buildPlanExport(o.study, report.input, report.pdf, ctx);
    files = built.files;
    warnings.push(...built.warnings);
  } catch (e) {
    const why = `The plan could not be made into DICOM: ${pacsProblem(e)}`;
    return {
      ok: false,
      problem: unread ? `${pacsProblem(unread)}; and ${why}` : why,
      files: [],
      warnings,
    };
  }
  if (unread)
    return {
      ok: false,
      problem: lost(
        unread,
        files,
        ' (made without the PACS: an empty patient module, no reference to the source images)',
      ),
      files,
      warnings,
    };
  const kB = files.reduce((n, f) => n + f.bytes.length, 0) / 1024;
  o.onStep(`Sending ${files.length} objects (${kB.toFixed(0)} kB) to ${name} (STOW-RS)…`);
  try {
    await o.to.store(ctx.modules.studyInstanceUid, files);
  } catch (e) {
    return { ok: false, problem: lost(e, files), files, warnings };
  }
  return {
    ok: true,
    server: name,
    studyInstanceUid: ctx.modules.studyInstanceUid,
    files,
    warnings,
  };
}
