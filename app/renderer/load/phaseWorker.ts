/** A residency worker: decodes the volumes the page posts (phaseDecode.ts), one at a time. */
import { decodePhase, type PhaseJob } from '../../shared/render/phaseDecode.ts';
import { StudyError } from '../../shared/study/schema.ts';

export type PhaseRequest = { id: number; job: PhaseJob };
export type PhaseReply =
  | { id: number; texels: Uint8Array; ranges: Uint8Array }
  | { id: number; error: string; file?: string; problem?: string };

const scope = self as unknown as {
  onmessage: ((e: MessageEvent<PhaseRequest>) => void) | null;
  postMessage(m: PhaseReply, transfer?: Transferable[]): void;
};
scope.onmessage = (e) => {
  const { id, job } = e.data;
  decodePhase(job).then(
    (r) => scope.postMessage({ id, ...r }, [r.texels.buffer, r.ranges.buffer]),
    (err: Error) =>
      scope.postMessage(
        err instanceof StudyError
          ? { id, error: err.message, file: err.file, problem: err.problem }
          : { id, error: err.message },
      ),
  );
};
