/**
 * bench:scale's late join: the stream of a one-hour heavy session (device moves, a comment a
 * minute), raw and after an editor's compaction, and a new member's time to the editor's state.
 */
import type { Redis } from 'ioredis';
import { inviteKeys, newInvite, viewerInvite } from '../../app/shared/scene/invite.ts';
import { readScene, setOccluder } from '../../app/shared/scene/sceneDoc.ts';
import { addComment } from '../../app/shared/scene/commentsDoc.ts';
import type { SignalingProcess } from '../support/signaling.ts';
import { joinRelay, until } from '../support/relayClient.ts';
import { plainComment } from '../support/comments.ts';

const log = (s: string) => process.stderr.write(`${s}\n`);
const now = () => performance.timeOrigin + performance.now();
const wait = (ms: number) => new Promise((r) => setTimeout(r, ms)); // pacing the editor

export async function lateJoinOnHourStream(on: SignalingProcess, db: Redis, HOUR_UPDATES: number) {
  const lateJoin: { case: string; streamEntries: number; lateJoinMs: number }[] = [];
  for (const compacted of [false, true]) {
    const invite = await newInvite(on.url);
    const room = (await inviteKeys(invite)).relayRoom;
    const editor = await joinRelay(invite, {
      compact: { afterFrames: compacted ? 200 : 1e9, connectedMs: 0 },
    });
    await until(() => editor.p.wsconnected, 15_000, 'editor');
    // One hour of heavy work, fast-forwarded: 7,200 updates (device moves and a comment a minute).
    for (let i = 0; i < HOUR_UPDATES; i++) {
      if (i % 120 === 0)
        addComment(editor.doc, plainComment('Dr P', `note ${i / 120}`, { time: i }), 'p');
      else setOccluder(editor.doc, { visible: true, position: [(i % 40) - 20, 1, 2] }, 'p');
      if (i % 100 === 99) await wait(300); // ~330 a second: within the relay's 400 frames/s
    }
    // Every update in the stream (each is one frame) before anything else.
    {
      const t = Date.now();
      while ((await db.xlen(`atrium:log:${room}`)) < HOUR_UPDATES && Date.now() - t < 60_000)
        await wait(200);
    }
    const summary = (d: typeof editor.doc) => {
      const st = readScene(d).state;
      return `${Object.keys(st.comments).length}|${st.occluder.position.join(',')}`;
    };
    const want = summary(editor.doc);
    // The stream as a joiner finds it: compacted by the editor at a keepalive (it tells the
    // stream's length), trimmed behind the snapshot once the entries are past the margin.
    if (compacted) {
      const t = Date.now();
      while ((await db.xlen(`atrium:log:${room}`)) > 1000 && Date.now() - t < 60_000)
        await wait(250);
    }
    editor.leave();
    const entries = await db.xlen(`atrium:log:${room}`);
    const t0 = now();
    const late = await joinRelay(viewerInvite(invite));
    await until(() => summary(late.doc) === want, 120_000, 'late joiner');
    const ms = now() - t0;
    lateJoin.push({
      case: compacted ? 'compacted (snapshot + stream after it)' : 'raw stream',
      streamEntries: entries,
      lateJoinMs: ms,
    });
    log(`late join (${compacted ? 'compacted' : 'raw'}): ${entries} entries, ${ms.toFixed(0)} ms`);
    late.leave();
  }
  return lateJoin;
}
