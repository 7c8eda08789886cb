/**
 * A session member on the relay path in Node: the app's own relay provider
 * (app/renderer/collab/relayProvider.ts, sealing socket and all) with `ws` as the socket, for
 * the relay tests and bench:scale. No browser, the same sealing.
 */
import WebSocket from 'ws';
import * as Y from 'yjs';
import { Awareness } from 'y-protocols/awareness';
import type { WebsocketProvider } from 'y-websocket';
import { openSealedRelay, PRESENCE_PROTOCOL } from '../../app/renderer/collab/relayProvider.ts';
import { FRAME_KINDS } from '../../app/shared/trust/keys.ts';
import { inviteKeys, relayEndpoints, type Invite } from '../../app/shared/scene/invite.ts';
import { createFrameCodec } from '../../app/shared/trust/frames.ts';
import type { SocketClass } from '../../app/shared/trust/sealedSocket.ts';

export interface RelayMember {
  doc: Y.Doc;
  awareness: Awareness;
  p: WebsocketProvider;
  refused: string[];
  members(): number;
  /** Stream-length frames the relay has sent it (the first follows its catch-up). */
  logs(): number;
  leave(): void;
}

export async function joinRelay(
  invite: Invite,
  o: {
    doc?: Y.Doc;
    compact?: { afterFrames: number; connectedMs: number };
    /**
     * Behave as an editor of the build before audience presence, as the others see it: its
     * presence has no protocol field, and it refuses audience presence unopened as a kind it
     * does not know (that build's codec).
     */
    olderBuild?: boolean;
  } = {},
): Promise<RelayMember> {
  const keys = await inviteKeys(invite);
  const doc = o.doc ?? new Y.Doc();
  const awareness = new Awareness(doc);
  const refused: string[] = [];
  let members = 0;
  let logs = 0;
  const codec = createFrameCodec(keys);
  if (o.olderBuild) {
    const open = codec.open.bind(codec);
    codec.open = async (f) =>
      f[1] === FRAME_KINDS.audience ? { ok: false, error: 'unknown frame kind' } : open(f);
  }
  const p = openSealedRelay({
    ...relayEndpoints(invite),
    keys,
    codec,
    doc,
    awareness,
    reject: (why) => refused.push(why),
    members: (n) => (members = n),
    logged: () => logs++,
    WebSocket: WebSocket as unknown as SocketClass,
    ...(o.compact ? { compact: o.compact } : {}),
  });
  if (o.olderBuild) awareness.setLocalStateField(PRESENCE_PROTOCOL.field, undefined);
  return {
    doc,
    awareness,
    p,
    refused,
    members: () => members,
    logs: () => logs,
    leave() {
      p.destroy();
      awareness.destroy();
    },
  };
}

/** Wait for a condition, polling (an explicit signal, never a fixed sleep). */
export async function until(ok: () => boolean, ms = 15_000, what = 'condition'): Promise<void> {
  const t0 = Date.now();
  while (!ok()) {
    if (Date.now() - t0 > ms) throw new Error(`timed out waiting for ${what}`);
    await new Promise((r) => setTimeout(r, 10));
  }
}

/** `until` for a condition that must be fetched (a server's health, a Redis key). */
export async function eventually(
  ok: () => Promise<boolean>,
  ms = 15_000,
  what = 'condition',
): Promise<void> {
  const t0 = Date.now();
  while (!(await ok().catch(() => false))) {
    if (Date.now() - t0 > ms) throw new Error(`timed out waiting for ${what}`);
    await new Promise((r) => setTimeout(r, 20));
  }
}
