/**
 * The plan's DICOM objects on disk and to the PACS (Node): the three files written to `out`
 * (or to a temporary folder when only sending), then STOWed where a server is given. A STOW
 * that fails loses nothing: the files stay in their folder and the error says where (a
 * temporary folder is removed only after the server confirmed every instance).
 */
import { mkdir, mkdtemp, rm, writeFile } from 'node:fs/promises';
import { tmpdir } from 'node:os';
import { join, resolve } from 'node:path';
import type { ReportInput } from '../../app/shared/plan/report.ts';
import type { Study } from '../../app/shared/study/reader.ts';
import { DicomWebError, type DicomWebServer } from '../import/dicomweb.ts';
import type { ExportContext } from './dicomDataset.ts';
import { storeInstances } from './dicomwebOut.ts';
import { buildPlanExport, type PlanFile } from './exportPlan.ts';

/** A STOW that failed: the server's error, and the folder that keeps the files. */
export class StowError extends Error {
  constructor(
    readonly serverError: DicomWebError,
    readonly folder: string,
  ) {
    super(`${serverError.message}; nothing is lost: the files are kept in ${folder}`);
    this.name = 'StowError';
  }
}

export interface ExportResult {
  files: PlanFile[];
  /** Where the files are: `out`, or null when they were sent from a temporary folder. */
  folder: string | null;
  sent: boolean;
  warnings: string[];
}

export async function exportPlan(o: {
  study: Study;
  report: ReportInput;
  pdf: Uint8Array;
  ctx: ExportContext;
  out?: string;
  server?: DicomWebServer;
}): Promise<ExportResult> {
  if (!o.out && !o.server)
    throw new Error('give a folder to write to, a server to send to, or both');
  const { files, warnings } = await buildPlanExport(o.study, o.report, o.pdf, o.ctx);
  const folder = o.out ? resolve(o.out) : await mkdtemp(join(tmpdir(), 'atrium-export-'));
  await mkdir(folder, { recursive: true });
  for (const f of files) await writeFile(join(folder, f.name), f.bytes);
  if (!o.server) return { files, folder, sent: false, warnings };
  try {
    await storeInstances(o.server, o.ctx.modules.studyInstanceUid, files);
  } catch (e) {
    if (e instanceof DicomWebError) throw new StowError(e, folder);
    throw e;
  }
  if (!o.out) await rm(folder, { recursive: true, force: true });
  return { files, folder: o.out ? folder : null, sent: true, warnings };
}
