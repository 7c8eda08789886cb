/**
 * bench:trust's cost figure: change → arrival p50 over the relay for a pair of members sealing
 * and signing as the app does (the relay checking their document frames) against a pair whose
 * codec only frames (no cryptography, in an older build's room where the relay checks nothing),
 * interleaved, and the bytes a sealed frame adds to its message.
 */
import * as Y from 'yjs';
import type { RoomKeys } from '../../app/shared/trust/keys.ts';
import { setOccluder } from '../../app/shared/scene/sceneDoc.ts';
import { inviteKeys, newInvite, type Invite } from '../../app/shared/scene/invite.ts';
import { concat } from '../../app/shared/trust/bytes.ts';
import {
  createFrameCodec,
  FRAME_VERSION,
  kindOf,
  type FrameCodec,
} from '../../app/shared/trust/frames.ts';
import { median } from './benchSupport.ts';
import { varLen, type Member } from './trustHarness.ts';

type Pair = (
  invite: Invite,
  codec?: () => Promise<FrameCodec>,
  relayRoom?: string,
) => Promise<readonly [Member, Member]>;

export async function sealingCost(pair: Pair, serverUrl: string, keys: RoomKeys) {
  /** Frames with the relay's framing and no cryptography: what the path costs without sealing. */
  const frame = async (m: Uint8Array) =>
    concat(Uint8Array.of(FRAME_VERSION, kindOf(m)!), new Uint8Array(13), m, new Uint8Array(80));
  const nullCodec = (): FrameCodec => ({
    canWrite: true,
    relayRoom: '',
    signForRelay: async () => null,
    seal: frame,
    sealForRelay: frame,
    open: async (f) => ({
      ok: true,
      kind: f[1] as 1,
      message: f.slice(15, f.length - 80),
      signed: true,
      hello: false,
    }),
  });
  const sealedPair = await pair(await newInvite(serverUrl));
  // In an older build's room (no writer in its name): the relay checks no signature there either.
  const plainInvite = await newInvite(serverUrl);
  const plainRoom = (await inviteKeys(plainInvite)).relayRoom.slice(0, 22);
  const plainPair = await pair(plainInvite, async () => nullCodec(), plainRoom);
  const lat = { sealed: [] as number[], plain: [] as number[] };
  let sealedBytes = 0,
    plainBytes = 0;
  for (let round = 0; round < 20; round++)
    for (const [name, [w, r]] of [
      ['sealed', sealedPair],
      ['plain', plainPair],
    ] as const)
      for (let i = 0; i < 10; i++) {
        const x = round * 10 + i + 1;
        // The receiver's document event, not a poll: no timer granularity in the figure.
        const arrived = new Promise<number>((ok) => {
          const seen = () => {
            const pose = r.doc.getMap('occluder').get('pose') as number[] | undefined;
            if (pose?.[0] !== x) return;
            r.doc.off('update', seen);
            ok(performance.now());
          };
          r.doc.on('update', seen);
        });
        const t0 = performance.now();
        setOccluder(w.doc, { position: [x, 0, 0] }, 'w');
        lat[name].push((await arrived) - t0);
      }
  {
    // Bytes on the wire per change: one sealed frame against the message it carries.
    const d = new Y.Doc();
    let msg = new Uint8Array(0);
    d.on('update', (u: Uint8Array) => (msg = Uint8Array.from([0, 2, ...varLen(u.length), ...u])));
    setOccluder(d, { position: [1, 2, 3] }, 'w');
    plainBytes = msg.length;
    sealedBytes = (await createFrameCodec(keys).seal(msg))!.length;
  }
  const sealedP50 = median(lat.sealed);
  const plainP50 = median(lat.plain);
  return { lat, sealedP50, plainP50, sealedBytes, plainBytes };
}
