/**
 * File ▸ Import and Open from PACS run the importer on a worker thread, so Electron's main
 * process (menus, IPC, the store) stays responsive for the minutes it takes, and Cancel is
 * immediate: the thread is terminated wherever it is (mid-registration included), and the
 * package's temp folder removed. Nothing appears at `out` unless the import finished. A PACS
 * import's instances that arrived whole stay in their resumable store (nodeInstanceStore.ts:
 * each is renamed into place once whole), so the same import after a Cancel asks only for the
 * rest.
 */
import { existsSync, readdirSync, rmSync } from 'node:fs';
import { basename, dirname, join } from 'node:path';
import { fileURLToPath } from 'node:url';
import { Worker } from 'node:worker_threads';
import { DicomWebError, type Credentials } from '../../preprocess/import/dicomweb.ts';
import type { ImportOptions } from '../../preprocess/import/nodeImport.ts';
import type { DicomWebImportOptions } from '../../preprocess/import/nodeDicomweb.ts';
import type { ImportReport, Progress } from '../../preprocess/import/pipeline.ts';
import { ImportError, type ImportNeed } from '../../preprocess/import/volume.ts';

/** The import thread's JS heap, MB (the voxels are outside it, in ArrayBuffers). */
export const IMPORT_HEAP_MB = 1024;

/** What goes to the thread: the options without callbacks or signal (not cloneable). */
export type ThreadImportOptions = Omit<ImportOptions, 'onProgress' | 'signal'>;

/** A PACS import's options as they cross to the thread: the server without fetch or signal. */
export type ThreadDicomWebOptions = Omit<
  DicomWebImportOptions,
  'onProgress' | 'signal' | 'server'
> & {
  server: { url: string; credentials?: Credentials; timeoutMs?: number };
};

/** What the thread runs: files (File ▸ Import) or a study's series from a PACS. */
export type ThreadJob =
  | { kind: 'files'; options: ThreadImportOptions }
  | { kind: 'dicomweb'; options: ThreadDicomWebOptions };

export type ThreadMessage =
  | { type: 'progress'; progress: Progress }
  | { type: 'done'; report: ImportReport }
  | { type: 'failed'; step: string; file: string | null; problem: string; need?: ImportNeed }
  | { type: 'dicomweb-failed'; server: string; what: string; problem: string; status?: number };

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

/** File ▸ Import on the import thread. */
export const runImportInThread = (
  opts: ThreadImportOptions,
  onProgress?: (p: Progress) => void,
  signal?: AbortSignal,
) => runInThread({ kind: 'files', options: opts }, onProgress, signal);

/**
 * A PACS import on the import thread; its failures are the DicomWebError they were there (the
 * server redacted, the series named).
 */
export const runDicomWebImportInThread = (
  opts: ThreadDicomWebOptions,
  onProgress?: (p: Progress) => void,
  signal?: AbortSignal,
) => runInThread({ kind: 'dicomweb', options: opts }, onProgress, signal);

function runInThread(
  job: ThreadJob,
  onProgress?: (p: Progress) => void,
  signal?: AbortSignal,
): Promise<ImportReport> {
  const out = job.options.out;
  return new Promise((ok, fail) => {
    if (signal?.aborted) return fail(new ImportError('import', null, 'cancelled'));
    // The thread's JS heap is capped (its voxels live in ArrayBuffers, which the importer's own
    // budget counts from the headers before reading: DEFAULT_MEMORY_BUDGET).
    const worker = new Worker(workerEntry(), {
      workerData: job,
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
        void worker.terminate().then(() => removeTemp(out));
        fail(new ImportError('import', null, 'cancelled'));
      });
    signal?.addEventListener('abort', abort);
    worker.on('message', (m: ThreadMessage) => {
      if (m.type === 'progress') onProgress?.(m.progress);
      else if (m.type === 'done') finish(() => ok(m.report));
      else if (m.type === 'dicomweb-failed')
        finish(() => fail(new DicomWebError(m.server, m.what, m.problem, m.status)));
      else finish(() => fail(new ImportError(m.step, m.file, m.problem, m.need)));
    });
    worker.on('error', (e) => finish(() => fail(new ImportError('import', null, e.message))));
    worker.on('exit', (code) =>
      finish(() => fail(new ImportError('import', null, `the import thread exited (${code})`))),
    );
  });
}
