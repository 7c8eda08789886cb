/**
 * The worker thread of File ▸ Import and Open from PACS (importThread.ts): runs the importer
 * (over files, or over a study's series retrieved from a DICOMweb server), posts progress.
 */
import { parentPort, workerData } from 'node:worker_threads';
import { DicomWebError } from '../../preprocess/import/dicomweb.ts';
import { importFromDicomWeb } from '../../preprocess/import/nodeDicomweb.ts';
import { runImport } from '../../preprocess/import/nodeImport.ts';
import type { Progress } from '../../preprocess/import/pipeline.ts';
import { failureOf } from '../../preprocess/import/volume.ts';
import type { ThreadJob, ThreadMessage } from './importThread.ts';

const post = (m: ThreadMessage) => parentPort!.postMessage(m);
const job = workerData as ThreadJob;
const onProgress = (progress: Progress) => post({ type: 'progress', progress });
try {
  const report =
    job.kind === 'dicomweb'
      ? await importFromDicomWeb({ ...job.options, onProgress })
      : await runImport({ ...job.options, onProgress });
  post({ type: 'done', report });
} catch (e) {
  if (e instanceof DicomWebError)
    post({
      type: 'dicomweb-failed',
      server: e.server,
      what: e.what,
      problem: e.problem,
      ...(e.status !== undefined ? { status: e.status } : {}),
    });
  else post({ type: 'failed', ...failureOf(e) });
}
