/**
 * The page's side of the in-app import: one worker per import, its progress and an ETA, cancel
 * (terminate: the worker stops wherever it is, nothing is stored), and the package as files.
 */
import type { ImportNeed } from '../../../preprocess/import/volume.ts';
import type { PickedStudy } from '../study/folderSource.ts';
import type {
  ImportRequest,
  ListRequest,
  NamedFile,
  SeriesRow,
  WorkerMessage,
} from './protocol.ts';

export interface ImportProgress {
  step: string;
  fraction: number;
  /** Seconds left, from the pace so far; null until there is a pace to go by. */
  etaSeconds: number | null;
}

export function formatEta(seconds: number | null): string {
  if (seconds === null || !Number.isFinite(seconds)) return '';
  const s = Math.max(1, Math.round(seconds));
  return s < 60 ? `about ${s} s left` : `about ${Math.floor(s / 60)} min ${s % 60} s left`;
}

/** An import's progress as the Import and Open from PACS sections say it. */
export const progressLine = (p: ImportProgress) =>
  `${p.step} — ${Math.round(p.fraction * 100)} % ${formatEta(p.etaSeconds)}`.trim();

export class ImportFailure extends Error {
  constructor(
    readonly step: string,
    readonly file: string | null,
    readonly problem: string,
    /** What the user can give for it to go through ('heartRate': the panel's field). */
    readonly need?: ImportNeed,
  ) {
    super(`${step}${file ? ` (${file})` : ''}: ${problem}`);
  }
}
export class ImportCancelled extends Error {
  constructor() {
    super('import cancelled');
  }
}

export interface RunningImport {
  result: Promise<PickedStudy & { seconds: number; warnings: string[] }>;
  cancel(): void;
}

export function startImport(
  request: Omit<ImportRequest, 'pipelinesBase'>,
  onProgress: (p: ImportProgress) => void,
): RunningImport {
  const worker = new Worker(new URL('./importWorker.ts', import.meta.url), { type: 'module' });
  const t0 = performance.now();
  type Done = PickedStudy & { seconds: number; warnings: string[] };
  let settle: { ok: (v: Done) => void; fail: (e: Error) => void };
  const result = new Promise<Done>((ok, fail) => {
    settle = { ok, fail };
  });
  const end = () => worker.terminate();
  worker.onmessage = (e: MessageEvent<WorkerMessage>) => {
    const m = e.data;
    if (m.type === 'progress') {
      const elapsed = (performance.now() - t0) / 1000;
      const etaSeconds =
        m.fraction > 0.02 && elapsed > 1 ? (elapsed * (1 - m.fraction)) / m.fraction : null;
      onProgress({ step: m.step, fraction: m.fraction, etaSeconds });
    } else if (m.type === 'done') {
      end();
      settle.ok({
        label: request.label,
        files: new Map(m.files),
        seconds: m.seconds,
        warnings: m.warnings,
      });
    } else if (m.type === 'failed') {
      end();
      settle.fail(new ImportFailure(m.step, m.file, m.problem, m.need));
    }
  };
  worker.onerror = (e) => {
    end();
    settle.fail(new ImportFailure('import', null, e.message || 'the import worker failed'));
  };
  worker.postMessage({
    ...request,
    pipelinesBase: new URL('pipelines/', document.baseURI).href,
  } satisfies ImportRequest);
  return {
    result,
    cancel() {
      end();
      settle.fail(new ImportCancelled());
    },
  };
}

/**
 * A picked DICOM folder's series, read in a worker of their own (tags only, no pixel): the
 * picker's rows and how many files were skipped as not DICOM. `cancel` ends the worker.
 */
export function listSeries(
  folder: string,
  files: NamedFile[],
): { result: Promise<{ series: SeriesRow[]; skipped: number }>; cancel(): void } {
  const worker = new Worker(new URL('./importWorker.ts', import.meta.url), { type: 'module' });
  let fail: (e: Error) => void = () => {};
  const result = new Promise<{ series: SeriesRow[]; skipped: number }>((ok, no) => {
    fail = no;
    worker.onmessage = (e: MessageEvent<WorkerMessage>) => {
      const m = e.data;
      if (m.type === 'series') ok({ series: m.series, skipped: m.skipped });
      else if (m.type === 'failed') no(new ImportFailure(m.step, m.file, m.problem));
      if (m.type !== 'ready') worker.terminate();
    };
    worker.onerror = (e) => {
      worker.terminate();
      no(new ImportFailure('read DICOM', null, e.message || 'the worker failed'));
    };
  });
  worker.postMessage({
    kind: 'list',
    folder,
    files,
    pipelinesBase: new URL('pipelines/', document.baseURI).href,
  } satisfies ListRequest);
  return {
    result,
    cancel() {
      worker.terminate();
      fail(new ImportCancelled());
    },
  };
}
