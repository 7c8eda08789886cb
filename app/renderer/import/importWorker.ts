/**
 * The in-app import (browser build), in a dedicated Web Worker so the page stays responsive: the
 * same pipeline as `npm run import` over the picked files, the package assembled in memory and
 * handed back whole only when every step succeeded. Cancel is the page terminating this worker:
 * it stops mid-registration, and nothing was stored.
 */
import { isImageName, memoryFiles, type ImportFile } from '../../../preprocess/import/io.ts';
import { importStudy } from '../../../preprocess/import/pipeline.ts';
import { failureOf } from '../../../preprocess/import/volume.ts';
import type { StudySink } from '../../shared/study/io.ts';
import { browserBackend } from './browserBackend.ts';
import { listDicomSeries } from '../../../preprocess/import/dicomSeries.ts';
import type { ImportRequest, ListRequest, NamedFile, WorkerMessage } from './protocol.ts';

const scope = self as unknown as {
  onmessage: ((e: MessageEvent<ImportRequest | ListRequest>) => void) | null;
  postMessage(m: WorkerMessage): void;
};
const post = (m: WorkerMessage) => scope.postMessage(m);

function memorySink(): StudySink & { files: Map<string, Blob> | null } {
  let pending = new Map<string, Blob>();
  const sink = {
    files: null as Map<string, Blob> | null,
    async write(path: string, bytes: Uint8Array) {
      pending.set(path, new Blob([bytes as Uint8Array<ArrayBuffer>]));
    },
    async commit() {
      sink.files = pending;
    },
    async abort() {
      pending = new Map();
    },
  };
  return sink;
}

const files = (fs: NamedFile[]) => memoryFiles(fs.map((f) => ({ name: f.name, blob: f.file })));
const natural = new Intl.Collator(undefined, { numeric: true });
/** The image headers among the picked files, in natural name order (the rest are data files). */
const volumes = (fs: NamedFile[]): ImportFile[] =>
  files(fs)
    .filter((f) => isImageName(f.name))
    .sort((a, b) => natural.compare(a.name, b.name));

/** Labels: a label map's header where one is picked, else the one file (a DICOM SEG). */
const labelsFile = (fs: NamedFile[]): ImportFile | undefined =>
  fs.some((f) => isImageName(f.name)) ? volumes(fs)[0] : files(fs)[0];

/** Ultrasound: the image headers when there are any, else every file (3D ultrasound DICOM). */
const ultrasound = (fs: NamedFile[]): ImportFile[] =>
  fs.some((f) => isImageName(f.name))
    ? volumes(fs)
    : files(fs).sort((a, b) => natural.compare(a.name, b.name));

async function list(r: ListRequest): Promise<void> {
  try {
    const { series, skipped } = await listDicomSeries(
      r.folder,
      files(r.files),
      browserBackend(r.pipelinesBase),
    );
    post({
      type: 'series',
      series: series.map(({ index, number, description, files }) => ({
        index,
        number,
        description,
        files,
      })),
      skipped: skipped.length,
    });
  } catch (err) {
    post({ type: 'failed', ...failureOf(err) });
  }
}

scope.onmessage = (e) => {
  const r = e.data;
  if (r.kind === 'list') return void list(r);
  void (async () => {
    try {
      const sink = memorySink();
      const t0 = performance.now();
      const report = await importStudy(
        {
          ...(r.mrDicomFolder !== undefined
            ? {
                mr: files(r.mr),
                mrDicomFolder: r.mrDicomFolder,
                ...(r.series !== undefined ? { series: r.series } : {}),
              }
            : { mr: volumes(r.mr) }),
          ...(r.us.length ? { us: ultrasound(r.us) } : {}),
          ...(r.labels.length ? { labels: labelsFile(r.labels)! } : {}),
          ...(r.heartRateBpm ? { heartRateBpm: r.heartRateBpm } : {}),
          ...(r.usTimes ? { usTimes: r.usTimes } : {}),
          ...(r.edPhase !== undefined ? { edPhase: r.edPhase } : {}),
          label: r.label,
          onProgress: (p) => post({ type: 'progress', ...p }),
        },
        sink,
        browserBackend(r.pipelinesBase),
      );
      post({
        type: 'done',
        files: [...sink.files!],
        seconds: (performance.now() - t0) / 1000,
        usPhases: report.usPhases,
        mrPhases: report.mrPhases,
        warnings: report.warnings,
      });
    } catch (err) {
      post({ type: 'failed', ...failureOf(err) });
    }
  })();
};
post({ type: 'ready' });
