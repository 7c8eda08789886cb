/**
 * The page's closure planner: once every MR phase is resident, each phase's defect is measured
 * in a worker (phase by phase, the page's copy of the texels sent and dropped), the rims'
 * directions are taken from the landmarks — a user's (the document's `plan.landmarks`), the
 * study's, else the patient's axes — and the rims measured again whenever the landmarks change.
 * Every peer measures the same study by the same code: the plan is the same everywhere.
 */
import {
  anglesOf,
  assemblePlan,
  rimDirections,
  type CyclePlan,
  type PhaseRims,
  type PlanCache,
} from '../../shared/plan/cycle.ts';
import type { RimId, RimLandmarks } from '../../shared/schema/rims.ts';
import type { Grid } from '../../shared/study/schema.ts';
import { asFullMrGrid } from '../../shared/schema/channels.ts';
import type { Residency } from '../gpu/residency.ts';
import type { PlanReply, PlanRequest } from './protocol.ts';

export interface PlanProgress {
  /** Phases measured so far, of `total`. */
  done: number;
  total: number;
  plan: CyclePlan | null;
  error: string | null;
}

export interface Planner {
  readonly progress: PlanProgress;
  /** Every MR phase is resident: measure. */
  start(res: Residency): void;
  /** The document's landmarks changed: measure the rims again. */
  setLandmarks(placed: RimLandmarks): void;
  on(fn: (p: PlanProgress) => void): () => void;
  dispose(): void;
}

export function createPlanner(studyLandmarks: Partial<Record<RimId, readonly number[]>>): Planner {
  const listeners = new Set<(p: PlanProgress) => void>();
  const progress: PlanProgress = { done: 0, total: 0, plan: null, error: null };
  let worker: Worker | null = null;
  let res: Residency | null = null;
  let placed: RimLandmarks = {};
  let cache: PlanCache | null = null;
  let run = 0,
    rimRun = 0;
  const emit = () => listeners.forEach((f) => f(progress));

  // One request in flight at a time: replies come back in order.
  let chain: Promise<unknown> = Promise.resolve();
  function ask(req: PlanRequest): Promise<PlanReply> {
    const send = () =>
      new Promise<PlanReply>((ok, fail) => {
        worker ??= new Worker(new URL('./planWorker.ts', import.meta.url), { type: 'module' });
        worker.onmessage = (e: MessageEvent<PlanReply>) => ok(e.data);
        worker.onerror = (e) => fail(new Error(`the plan worker failed: ${e.message}`));
        worker.postMessage(req);
      });
    const p = chain.then(send);
    chain = p.catch(() => undefined);
    return p;
  }
  const grid = (): Grid => res!.mrGrid;
  const texels = (k: number) => asFullMrGrid(res!.mrData[k]!, res!.mrLayout);

  async function rims(mine: number) {
    if (!cache) return;
    const directions = rimDirections(cache.shapes, studyLandmarks, placed);
    const angles = anglesOf(directions);
    const phaseRims: (PhaseRims | null)[] = [],
      ms: number[] = [];
    for (const [k, s] of cache.shapes.entries()) {
      if (!s.ok) {
        phaseRims.push(null);
        continue;
      }
      const { ok: _ok, ms: _ms, ...shape } = s;
      const r = await ask({
        type: 'rims',
        phase: k,
        grid: grid(),
        texels: texels(k),
        shape,
        angles,
      });
      if (mine !== rimRun) return;
      phaseRims.push(r.type === 'rims' ? r.rims : null);
      ms.push(r.type === 'rims' ? r.ms : 0);
    }
    progress.plan = assemblePlan(cache.shapes, directions, phaseRims, ms);
    emit();
  }

  async function measure(mine: number) {
    const n = res!.mrData.length;
    const shapes: PlanCache['shapes'] = [];
    progress.total = n;
    for (let k = 0; k < n; k++) {
      const r = await ask({ type: 'shape', phase: k, grid: grid(), texels: texels(k) });
      if (mine !== run) return;
      shapes.push(
        r.type === 'shape'
          ? r.shape
          : { ok: false, reason: r.type === 'failed' ? r.problem : '?', plane: null, ms: 0 },
      );
      progress.done = k + 1;
      emit();
    }
    cache = { shapes };
    await rims(++rimRun);
  }

  const fail = (e: unknown) => {
    progress.error = (e as Error).message;
    emit();
  };
  return {
    progress,
    start(r) {
      res = r;
      void measure(++run).catch(fail);
    },
    setLandmarks(next) {
      if (JSON.stringify(next) === JSON.stringify(placed)) return;
      placed = next;
      if (cache) void rims(++rimRun).catch(fail);
    },
    on(fn) {
      listeners.add(fn);
      return () => void listeners.delete(fn);
    },
    dispose() {
      run++;
      rimRun++;
      worker?.terminate();
      worker = null;
      listeners.clear();
    },
  };
}
