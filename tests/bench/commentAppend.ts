/**
 * bench:trust's store figure: one comment's append to a real SQLite store (app/main/store.ts,
 * synchronous=FULL, fsync included) in an empty room and at 10,000 comments, and whether the
 * comment past the cap is refused with none evicted.
 */
import { mkdtemp, rm } from 'node:fs/promises';
import { tmpdir } from 'node:os';
import { join } from 'node:path';
import * as Y from 'yjs';
import { addComment } from '../../app/shared/scene/sceneDoc.ts';
import { MAX_COMMENTS } from '../../app/shared/schema/fields.ts';
import { openStore } from '../../app/main/store.ts';
import { median } from './benchSupport.ts';

export async function commentAppendCost() {
  const storeDir = await mkdtemp(join(tmpdir(), 'atrium-store-'));
  const store = openStore(join(storeDir, 'bench.sqlite'));
  const room = 'bench-room';
  const writer = new Y.Doc();
  let pending: Uint8Array[] = [];
  writer.on('update', (u: Uint8Array) => pending.push(u));
  const comment = (i: number) =>
    addComment(
      writer,
      {
        author: `Dr ${i % 7}`,
        text: `Finding ${i}: rim measured at phase ${i % 20}`,
        time: 1_700_000_000_000 + i,
        phase: i % 20,
        anchor: [i % 50, 1, 2],
        camera: null,
        parent: null,
      },
      'me',
    );
  const appendCost = (n: number) => {
    const t: number[] = [];
    for (let k = 0; k < n; k++) {
      pending = [];
      comment(1_000_000 + k + store.rows(room));
      const u = pending[0]!;
      const t0 = performance.now();
      store.append(room, u);
      t.push(performance.now() - t0);
    }
    return median(t);
  };
  const appendMsAt0 = appendCost(20);
  // Fill to 9,950 in batches (each one update under the size cap), then time the last 50 appends.
  for (let n = writer.getMap('comments').size; n < MAX_COMMENTS - 50;) {
    pending = [];
    const k = Math.min(500, MAX_COMMENTS - 50 - n);
    writer.transact(() => {
      for (let i = 0; i < k; i++) comment(n + i);
    });
    n += k;
    store.append(room, Y.mergeUpdates(pending));
  }
  const appendMsAt10k = appendCost(50);
  const storedComments = store.comments(room).length;
  let capRefusesNew = false;
  try {
    comment(-1);
  } catch {
    capRefusesNew = writer.getMap('comments').size === MAX_COMMENTS;
  }
  store.close();
  await rm(storeDir, { recursive: true, force: true });
  return { appendMsAt0, appendMsAt10k, storedComments, capRefusesNew };
}
