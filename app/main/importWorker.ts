/** The worker thread of File ▸ Import (importThread.ts): runs the importer, posts progress. */
import { parentPort, workerData } from 'node:worker_threads';
import { runImport } from '../../preprocess/import/nodeImport.ts';
import { failureOf } from '../../preprocess/import/volume.ts';
import type { ThreadImportOptions, ThreadMessage } from './importThread.ts';

const post = (m: ThreadMessage) => parentPort!.postMessage(m);
try {
  const report = await runImport({
    ...(workerData as ThreadImportOptions),
    onProgress: (progress) => post({ type: 'progress', progress }),
  });
  post({ type: 'done', report });
} catch (e) {
  post({ type: 'failed', ...failureOf(e) });
}
