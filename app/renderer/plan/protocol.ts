/** The page ↔ plan worker messages (structured clone; texels are copies, the page keeps its own). */
import type { Grid } from '../../shared/study/schema.ts';
import type { DefectResult, RimAngles } from '../../shared/plan/defect.ts';
import type { DefectMeasure } from '../../shared/plan/defect.ts';
import type { PhaseRims } from '../../shared/plan/cycle.ts';

export type PlanRequest =
  | { type: 'shape'; phase: number; grid: Grid; texels: Uint8Array }
  | {
      type: 'rims';
      phase: number;
      grid: Grid;
      texels: Uint8Array;
      shape: DefectMeasure;
      angles: RimAngles;
    };

export type PlanReply =
  | { type: 'shape'; phase: number; shape: DefectResult & { ms: number } }
  | { type: 'rims'; phase: number; rims: PhaseRims; ms: number }
  | { type: 'failed'; phase: number; problem: string };
