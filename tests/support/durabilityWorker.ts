/**
 * The writer of the kill -9 harness: appends comments to a room of a real store as fast as it
 * can (compacting now and then) and prints `ack <seq> <id>` after each append returned — i.e.
 * after the transaction is durable. The parent kills it with SIGKILL at a random moment.
 *   node worker.mjs <store path> <room> <cycle>
 */
import * as Y from 'yjs';
import { openStore } from '../../app/main/store.ts';
import { addComment } from '../../app/shared/scene/sceneDoc.ts';
import { plainComment } from './comments.ts';

const [path, room, cycle] = process.argv.slice(2) as [string, string, string];
const store = openStore(path);
const doc = new Y.Doc();
Y.applyUpdate(doc, store.load(room), 'load');
let pendingId = '';
doc.on('update', (u: Uint8Array, origin: unknown) => {
  if (origin === 'load') return;
  const seq = store.append(room, u);
  // Linux pipes are synchronous for process.stdout: once written, the parent can read it.
  process.stdout.write(`ack ${seq} ${pendingId}\n`);
});
let i = 0;
const step = () => {
  for (let k = 0; k < 5; k++) {
    pendingId = `c${cycle}x${i++}`;
    const text = `comment ${pendingId} ${'·'.repeat(i % 50)}`;
    addComment(
      doc,
      plainComment('Dr Durable', text, { time: Date.now(), phase: i % 20 }),
      'me',
      pendingId,
    );
    if (i % 37 === 0) store.compact(room);
  }
  setImmediate(step);
};
process.stdout.write('ready\n');
step();
