/**
 * The session clock: every peer shows the phase computed from the playback record and one
 * shared time, so peers estimate their offset to the session NTP-style over Awareness (which
 * every provider carries: WebRTC data channels and the relay alike).
 *
 * - Only the session's editors may hold the time (`eligible`, `canLead`): a viewer follows it, and
 *   what a viewer publishes about the clock cannot move anyone else's (frames.ts strips it).
 * - The reference is the longest-established peer: among peers whose clock is 'reference' or
 *   'synced', the smallest (established, clientID), where `established` is the session time at
 *   which the peer first became either, frozen from then on and published. Every peer elects
 *   from the same published numbers, so all agree. When nobody is established yet (peers that
 *   start together), the smallest client id becomes the reference. A newcomer spends a grace
 *   period 'alone' before it may claim the reference for itself, so it never takes the clock
 *   from a running session. A follower is 'synced' (and so established) only once its
 *   reference is, and never before it: its own stamp is its offset's estimate, off by up to
 *   half a round trip, and the reference may have stamped its own after answering the first
 *   ping, so an unclamped stamp could precede the reference's and hand it the clock.
 * - A peer pings the reference ({to, seq, t0}); the reference answers in its own state
 *   ({seq, t0, t1 = its session time on receipt, t2 = when it answered}); on the answer at t3
 *   the sample gives NTP's offset ((t1 − t0) + (t2 − t3)) / 2 and delay (t3 − t0) − (t2 − t1).
 *   The estimate is the sample with the smallest delay among the latest few ("best of").
 * - A peer that becomes the reference keeps its offset: the session time runs on without a jump
 *   when the old reference leaves.
 */
import type { Awareness } from 'y-protocols/awareness';

export type ClockStatus = 'alone' | 'reference' | 'syncing' | 'synced';

export interface ClockSample {
  t0: number;
  t1: number;
  /** When the reference answered (t1 when not reported). */
  t2?: number;
  t3: number;
}

/** Best-of filter: the sample with the smallest round trip. */
export function bestSample(samples: readonly ClockSample[]): {
  offsetMs: number;
  rttMs: number;
} | null {
  let best: { offsetMs: number; rttMs: number } | null = null;
  for (const s of samples) {
    const t2 = s.t2 ?? s.t1;
    const delay = s.t3 - s.t0 - (t2 - s.t1);
    if (!Number.isFinite(s.t0 + s.t1 + t2 + s.t3) || s.t3 < s.t0 || t2 < s.t1 || delay < 0)
      continue;
    if (!best || delay < best.rttMs)
      best = { offsetMs: (s.t1 - s.t0 + (t2 - s.t3)) / 2, rttMs: delay };
  }
  return best;
}

interface ClockField {
  status: ClockStatus;
  /** Session time at which this peer became established; null before. */
  established: number | null;
  ping: { to: number; seq: number; t0: number } | null;
  pongs: Record<string, { seq: number; t0: number; t1: number; t2: number }>;
}

export interface ClockSyncOptions {
  /** Grace period before a lone peer claims the reference. */
  aloneMs: number;
  /** Pings in the burst after a reference change, and their spacing. */
  burst: number;
  burstGapMs: number;
  /** Spacing of maintenance pings. */
  periodMs: number;
  /** A ping unanswered for this long is dropped. */
  timeoutMs: number;
  /** Samples kept for the best-of filter. */
  keep: number;
  /**
   * Whether a peer's presence may hold the session's time: the session's editors only (their
   * role survives only in presence signed by the write key, frames.ts); viewers follow it.
   */
  eligible: (state: unknown) => boolean;
  /** Whether this window may hold it (an editor, or a review alone). */
  canLead: () => boolean;
}

const DEFAULTS: ClockSyncOptions = {
  aloneMs: 1500,
  burst: 8,
  burstGapMs: 40,
  periodMs: 2000,
  timeoutMs: 1000,
  keep: 8,
  eligible: () => true,
  canLead: () => true,
};

export interface ClockSync {
  /** Session time in ms. */
  now(): number;
  readonly status: ClockStatus;
  /** Estimated offset of the session to this peer's local clock (session − local), ms. */
  readonly offsetMs: number;
  /** Round trip of the sample in use, ms (null when reference or alone). */
  readonly rttMs: number | null;
  readonly reference: number | null;
  readonly samples: number;
  on(fn: () => void): void;
  destroy(): void;
}

const isFiniteNum = (v: unknown): v is number => typeof v === 'number' && Number.isFinite(v);

/** Read a peer's clock field defensively: awareness states are untrusted. */
function peerClock(state: unknown): ClockField | null {
  const c = (state as { clock?: unknown } | null)?.clock as Partial<ClockField> | undefined;
  if (!c || typeof c !== 'object') return null;
  if (!['alone', 'reference', 'syncing', 'synced'].includes(c.status as string)) return null;
  if (c.established !== null && !isFiniteNum(c.established)) return null;
  // A reference or synced peer is established; a resyncing one may be too.
  if ((c.status === 'reference' || c.status === 'synced') && c.established === null) return null;
  return {
    status: c.status as ClockStatus,
    established: c.established,
    ping:
      c.ping && isFiniteNum(c.ping.to) && isFiniteNum(c.ping.seq) && isFiniteNum(c.ping.t0)
        ? c.ping
        : null,
    pongs: c.pongs && typeof c.pongs === 'object' ? c.pongs : {},
  };
}

export function createClockSync(
  awareness: Awareness,
  localNow: () => number,
  options: Partial<ClockSyncOptions> = {},
): ClockSync {
  const o = { ...DEFAULTS, ...options };
  const me = awareness.clientID;
  let offset = 0;
  let status: ClockStatus = 'alone';
  let reference: number | null = null;
  let samples: ClockSample[] = [];
  let rtt: number | null = null;
  let seq = 0;
  let pending: { seq: number; t0: number } | null = null;
  let burstLeft = 0;
  let nextPingAt = 0;
  let lastPublished = '';
  let established: number | null = null;
  const known = new Map<number, ClockStatus>();
  let timer: ReturnType<typeof setTimeout> | undefined;
  const aloneSince = localNow();
  const listeners = new Set<() => void>();
  const pongs: ClockField['pongs'] = {};
  let ping: ClockField['ping'] = null;
  let destroyed = false;

  const sessionNow = () => localNow() + offset;
  /** The current reference's published `established` (null when it has none yet). */
  const referenceEstablished = () =>
    reference === null || reference === me
      ? null
      : (peerClock(awareness.getStates().get(reference))?.established ?? null);
  const publish = () => {
    if (destroyed) return;
    if ((status === 'reference' || status === 'synced') && established === null) {
      established = sessionNow();
      // A follower became established after its reference, whatever its estimate says.
      const ref = status === 'synced' ? referenceEstablished() : null;
      if (ref !== null && established <= ref)
        established = ref + Math.max(1e-3, Math.abs(ref) * Number.EPSILON);
    }
    const field: ClockField = { status, established, ping, pongs: { ...pongs } };
    lastPublished = `${status}|${ping?.seq ?? ''}|${Math.round(offset * 1000)}`;
    awareness.setLocalStateField('clock', field);
    emit();
  };
  const emit = () => listeners.forEach((f) => f());

  function elect(): number | null {
    const peers: { id: number; c: ClockField }[] = [];
    awareness.getStates().forEach((s, id) => {
      const c = id === me || !o.eligible(s) ? null : peerClock(s);
      if (c) peers.push({ id, c });
    });
    if (peers.length === 0) return null;
    const mine = { id: me, c: { status, established } as ClockField };
    const all = o.canLead() ? [...peers, mine] : peers;
    const settled = all.filter((p) => p.c.established !== null);
    if (!settled.length) return Math.min(...all.map((p) => p.id));
    settled.sort((a, b) => a.c.established! - b.c.established! || a.id - b.id);
    return settled[0]!.id;
  }

  function schedule(ms: number) {
    clearTimeout(timer);
    if (!destroyed) timer = setTimeout(tick, Math.max(0, ms));
  }

  /** Elect the reference, then ping it when a ping is due. Cheap: safe to call on any change. */
  function tick() {
    if (destroyed) return;
    const t = localNow();
    const ref = elect();
    if (ref === null) {
      // Alone: after the grace period this peer is the reference of its own session.
      if (status !== 'alone' || t - aloneSince >= o.aloneMs) status = 'reference';
      reference = status === 'reference' ? me : null;
      pending = null;
      rtt = null;
      if (ping) ping = null;
      publishIfChanged();
      return schedule(status === 'alone' ? o.aloneMs - (t - aloneSince) : o.periodMs);
    }
    if (ref !== reference) {
      reference = ref;
      samples = [];
      pending = null;
      ping = null;
      burstLeft = ref === me ? 0 : o.burst;
      nextPingAt = t;
      if (ref !== me) status = 'syncing';
    }
    if (ref === me) {
      status = 'reference';
      rtt = null;
      publishIfChanged();
      return schedule(o.periodMs);
    }
    // Synced once there is an estimate and the reference is established.
    if (status === 'syncing' && bestSample(samples) && referenceEstablished() !== null)
      status = 'synced';
    if (pending && t - pending.t0 >= o.timeoutMs) {
      pending = null; // lost: try again
      nextPingAt = t;
    }
    if (!pending && t >= nextPingAt) {
      pending = { seq: ++seq, t0: t };
      ping = { to: ref, seq: pending.seq, t0: pending.t0 };
      publish();
    } else publishIfChanged();
    schedule(pending ? o.timeoutMs : nextPingAt - t);
  }

  function publishIfChanged() {
    const key = `${status}|${ping?.seq ?? ''}|${Math.round(offset * 1000)}`;
    if (key !== lastPublished) publish();
  }

  const onChange = ({ added, updated, removed }: Record<string, number[]>) => {
    const t = localNow();
    const others = (ids: number[]) => ids.filter((id) => id !== me);
    let electionNeeded = others(removed!).length > 0 || others(added!).length > 0;
    const answered: number[] = [];
    for (const id of others([...added!, ...updated!])) {
      const c = peerClock(awareness.getStates().get(id));
      if (!c) continue;
      // Answer a ping addressed to this peer with the session time of its arrival (a window
      // that may not hold the session's time answers none).
      if (c.ping && c.ping.to === me && o.canLead() && pongs[id]?.seq !== c.ping.seq) {
        const t1 = sessionNow();
        pongs[id] = { seq: c.ping.seq, t0: c.ping.t0, t1, t2: t1 };
        answered.push(id);
      }
      // A pong for the pending ping, from the reference.
      const p = c.pongs[String(me)];
      if (
        id === reference &&
        pending &&
        p &&
        p.seq === pending.seq &&
        isFiniteNum(p.t0) &&
        isFiniteNum(p.t1) &&
        p.t0 === pending.t0
      ) {
        samples.push({ t0: p.t0, t1: p.t1, t2: isFiniteNum(p.t2) ? p.t2 : p.t1, t3: t });
        if (samples.length > o.keep) samples.shift();
        const best = bestSample(samples);
        if (best) {
          offset = best.offsetMs;
          rtt = best.rttMs;
        }
        pending = null;
        ping = null;
        if (burstLeft > 0) burstLeft--;
        nextPingAt = t + (burstLeft > 0 ? o.burstGapMs : o.periodMs);
        electionNeeded = true;
        emit();
      }
      const before = known.get(id);
      if (before !== c.status) electionNeeded = true;
      known.set(id, c.status);
    }
    for (const id of others(removed!)) {
      delete pongs[id];
      known.delete(id);
    }
    if (answered.length) {
      // t2: the moment the answers leave (after this handler's own work).
      const t2 = sessionNow();
      for (const id of answered) pongs[id]!.t2 = Math.max(pongs[id]!.t1, t2);
      publish();
    }
    if (electionNeeded) tick();
  };
  awareness.on('change', onChange);
  publish();
  tick();

  return {
    now: sessionNow,
    get status() {
      return status;
    },
    get offsetMs() {
      return offset;
    },
    get rttMs() {
      return rtt;
    },
    get reference() {
      return reference;
    },
    get samples() {
      return samples.length;
    },
    on: (fn) => void listeners.add(fn),
    destroy() {
      destroyed = true;
      clearTimeout(timer);
      awareness.off('change', onChange);
    },
  };
}
