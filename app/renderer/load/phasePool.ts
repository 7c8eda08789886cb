/**
 * A pool of residency workers (phaseWorker.ts): `run` hands a job to the next idle worker and
 * resolves with the decoded volume (its buffers transferred back). Where module workers cannot
 * start, the same decode runs on the page (slower, identical bytes).
 */
import { decodePhase, type PhaseJob, type PhaseResult } from '../../shared/render/phaseDecode.ts';
import { StudyError } from '../../shared/study/schema.ts';
import type { PhaseReply } from './phaseWorker.ts';

export interface PhasePool {
  readonly size: number;
  run(job: PhaseJob): Promise<PhaseResult>;
  dispose(): void;
}

const onPage: PhasePool = { size: 0, run: decodePhase, dispose() {} };

/** `size` workers; 0 (or no module workers) decodes on the page. */
export function createPhasePool(size: number): PhasePool {
  size = Math.min(8, Math.floor(size) || 0); // NaN or less than one: on the page
  if (size <= 0) return onPage;
  const workers: Worker[] = [];
  try {
    for (let i = 0; i < size; i++)
      workers.push(new Worker(new URL('./phaseWorker.ts', import.meta.url), { type: 'module' }));
  } catch {
    for (const w of workers) w.terminate();
    return onPage;
  }
  const idle = [...workers];
  const waiting: (() => void)[] = [];
  const pending = new Map<number, { ok: (r: PhaseResult) => void; fail: (e: Error) => void }>();
  let nextId = 0;
  let disposed = false;
  for (const w of workers) {
    w.onmessage = (e: MessageEvent<PhaseReply>) => {
      const m = e.data;
      const p = pending.get(m.id);
      pending.delete(m.id);
      idle.push(w);
      waiting.shift()?.();
      if (!p) return;
      if ('error' in m)
        p.fail(m.file !== undefined ? new StudyError(m.file, m.problem!) : new Error(m.error));
      else p.ok({ texels: m.texels, ranges: m.ranges });
    };
    w.onerror = (e) => {
      e.preventDefault();
      for (const p of pending.values()) p.fail(new Error(`a loading worker failed: ${e.message}`));
      pending.clear();
    };
  }
  return {
    size,
    async run(job) {
      while (!idle.length) await new Promise<void>((ok) => waiting.push(ok));
      if (disposed) throw new Error('loading stopped');
      const w = idle.pop()!;
      const id = nextId++;
      return new Promise<PhaseResult>((ok, fail) => {
        pending.set(id, { ok, fail });
        // Copied, not transferred: a source may keep the bytes it handed out (a peer fetch).
        w.postMessage({ id, job });
      });
    },
    dispose() {
      disposed = true;
      for (const w of workers) w.terminate();
      for (const p of pending.values()) p.fail(new Error('loading stopped'));
      pending.clear();
      for (const ok of waiting.splice(0)) ok();
    },
  };
}
