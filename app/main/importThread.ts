/**
 * File ▸ Import runs the importer on a worker thread, so Electron's main process (menus, IPC,
 * the store) stays responsive for the minutes it takes, and Cancel is immediate: the thread is
 * terminated wherever it is (mid-registration included), and the package's temp folder removed.
 * Nothing appears at `out` unless the import finished.
 */
import { existsSync, readdirSync, rmSync } from 'node:fs';
import { basename, dirname, join } from 'node:path';
import { fileURLToPath } from 'node:url';
import { Worker } from 'node:worker_threads';
import type { ImportOptions } from '../../preprocess/import/nodeImport.ts';
import type { ImportReport, Progress } from '../../preprocess/import/pipeline.ts';
import { ImportError } from '../../preprocess/import/volume.ts';

/** The import thread's JS heap, MB (the voxels are outside it, in ArrayBuffers). */
export const IMPORT_HEAP_MB = 1024;

/** What goes to the thread: the options without callbacks or signal (not cloneable). */
export type ThreadImportOptions = Omit<ImportOptions, 'onProgress' | 'signal'>;

export type ThreadMessage =
  | { type: 'progress'; progress: Progress }
  | { type: 'done'; report: ImportReport }
  | { type: 'failed'; step: string; file: string | null; problem: string };

/** The bundled worker beside main.js; from source (tests, tsx) the .ts through tsx. */
function workerEntry(): URL {
  const js = new URL('./importWorker.js', import.meta.url);
  return existsSync(fileURLToPath(js)) ? js : new URL('./importWorkerSource.mjs', import.meta.url);
}

/** Temp folders the package writer leaves beside `out` when its thread is stopped mid-write. */
function removeTemp(out: string) {
  const dir = dirname(out);
  if (!existsSync(dir)) return;
  for (const f of readdirSync(dir))
    if (f.startsWith(`${basename(out)}.tmp-`))
      rmSync(join(dir, f), { recursive: true, force: true });
}

export function runImportInThread(
  opts: ThreadImportOptions,
  onProgress?: (p: Progress) => void,
  signal?: AbortSignal,
): Promise<ImportReport> {
  return new Promise((ok, fail) => {
    if (signal?.aborted) return fail(new ImportError('import', null, 'cancelled'));
    // The thread's JS heap is capped (its voxels live in ArrayBuffers, which the importer's own
    // budget counts from the headers before reading: DEFAULT_MEMORY_BUDGET).
    const worker = new Worker(workerEntry(), {
      workerData: opts,
      resourceLimits: { maxOldGenerationSizeMb: IMPORT_HEAP_MB },
    });
    let settled = false;
    const finish = (f: () => void) => {
      if (settled) return;
      settled = true;
      signal?.removeEventListener('abort', abort);
      f();
    };
    const abort = () =>
      finish(() => {
        void worker.terminate().then(() => removeTemp(opts.out));
        fail(new ImportError('import', null, 'cancelled'));
      });
    signal?.addEventListener('abort', abort);
    worker.on('message', (m: ThreadMessage) => {
      if (m.type === 'progress') onProgress?.(m.progress);
      else if (m.type === 'done') finish(() => ok(m.report));
      else finish(() => fail(new ImportError(m.step, m.file, m.problem)));
    });
    worker.on('error', (e) => finish(() => fail(new ImportError('import', null, e.message))));
    worker.on('exit', (code) =>
      finish(() => fail(new ImportError('import', null, `the import thread exited (${code})`))),
    );
  });
}
