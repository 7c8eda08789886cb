/**
 * The closure plan's measurements off the page's thread: one phase's defect (septal plane,
 * outline, diameters) or its rims per message. Holds nothing between messages.
 */
import { measureDefect, measureRims } from '../../shared/plan/defect.ts';
import type { PlanReply, PlanRequest } from './protocol.ts';

const post = (m: PlanReply) => (self as unknown as Worker).postMessage(m);

self.onmessage = (e: MessageEvent<PlanRequest>) => {
  const m = e.data;
  const t0 = performance.now();
  try {
    if (m.type === 'shape')
      post({
        type: 'shape',
        phase: m.phase,
        shape: { ...measureDefect(m.texels, m.grid), ms: performance.now() - t0 },
      });
    else
      post({
        type: 'rims',
        phase: m.phase,
        rims: measureRims(m.texels, m.grid, m.shape, m.angles),
        ms: performance.now() - t0,
      });
  } catch (err) {
    post({ type: 'failed', phase: m.phase, problem: (err as Error).message });
  }
};
