/**
 * bench:scale's viewers, one process of them (forked by scale.ts): each a session member on the
 * relay path (the app's relay provider and sealing, `ws` as the socket), viewer link. It reports
 * to the parent over IPC when every viewer is connected, and keeps, for every change the
 * presenter makes (the occluder's x is its sequence number), the arrival time of each viewer
 * (performance.timeOrigin + now: one clock for every process on the machine) until the parent
 * collects them after the run — no message per arrival while the changes are measured.
 */
import { parseInvite } from '../../app/shared/scene/invite.ts';
import { readScene } from '../../app/shared/scene/sceneDoc.ts';
import { joinRelay, type RelayMember } from '../support/relayClient.ts';

type Command =
  | { type: 'join'; fragments: string[]; presence: boolean }
  | { type: 'state' }
  | { type: 'collect' }
  | { type: 'leave' };

const send = (m: unknown) => process.send!(m);
const now = () => performance.timeOrigin + performance.now();
let viewers: RelayMember[] = [];
let arrivals: { viewer: number; seq: number; t: number }[] = [];

process.on('message', (c: Command) => {
  void (async () => {
    if (c.type === 'join') {
      arrivals = [];
      viewers = await Promise.all(
        c.fragments.map(async (f, i) => {
          const m = await joinRelay(parseInvite(f)!);
          // Viewers that share no presence: the diagnosis of the p99 tail (their renewals).
          if (!c.presence) m.awareness.setLocalState(null);
          let last = -1;
          m.doc.on('update', () => {
            const x = readScene(m.doc).state.occluder.position[0];
            if (x !== last) {
              last = x;
              arrivals.push({ viewer: i, seq: x, t: now() });
            }
          });
          return m;
        }),
      );
      const wait = () =>
        viewers.every((v) => v.p.wsconnected && v.p.synced)
          ? send({ type: 'joined' })
          : setTimeout(wait, 20);
      wait();
    } else if (c.type === 'state') {
      send({
        type: 'state',
        seqs: viewers.map((v) => readScene(v.doc).state.occluder.position[0]),
        connected: viewers.filter((v) => v.p.wsconnected).length,
        refused: viewers.reduce((a, v) => a + v.refused.length, 0),
      });
    } else if (c.type === 'collect') {
      send({ type: 'arrivals', arrivals });
      arrivals = [];
    } else if (c.type === 'leave') {
      for (const v of viewers) v.leave();
      viewers = [];
      send({ type: 'left' });
    }
  })();
});
send({ type: 'ready' });
