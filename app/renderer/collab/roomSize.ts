/**
 * How many are in a room: one number from the signaling server's `/size/<room>` WebSocket (the
 * page's CSP allows ws: only, no fetch to it). The session asks it to decide a large session.
 */
import type { Invite } from '../../shared/scene/invite.ts';
import type { SocketClass } from '../../shared/trust/sealedSocket.ts';

/** Subscribers of the room on the signaling server (null: it could not say). */
export async function roomSize(inv: Invite, timeoutMs = 3000): Promise<number | null> {
  const WS = globalThis.WebSocket as unknown as SocketClass;
  return new Promise((ok) => {
    let done = false;
    let ws: ReturnType<typeof open> | null = null;
    const open = () => new WS(`${inv.signal}/size/${inv.room}`);
    const finish = (n: number | null) => {
      if (!done) ok(n);
      done = true;
      clearTimeout(timer);
      if (ws && ws.readyState < 2) ws.close();
    };
    const timer = setTimeout(() => finish(null), timeoutMs);
    try {
      ws = open();
      ws.onmessage = (ev) => {
        try {
          const m = JSON.parse(String(ev.data)) as { subscribers?: unknown };
          finish(typeof m.subscribers === 'number' ? m.subscribers : null);
        } catch {
          finish(null);
        }
      };
      ws.onerror = () => finish(null);
      ws.onclose = () => finish(null);
    } catch {
      finish(null);
    }
  });
}
