/** A thread of the CPU reference (tests/support/reference.ts): draws the rows it is asked for. */
import { parentPort } from 'node:worker_threads';
import { renderReferenceRows, type ReferenceScene } from '../../app/shared/render/cpuRaycast.ts';

parentPort!.on(
  'message',
  (m: { id: number; scene: ReferenceScene; first: number; step: number }) => {
    const rows = renderReferenceRows(m.scene, m.first, m.step);
    parentPort!.postMessage({ id: m.id, rows }, [rows.buffer as ArrayBuffer]);
  },
);
