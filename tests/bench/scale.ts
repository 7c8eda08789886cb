/**
 * npm run bench:scale — the blind relay past one host, measured on this machine in one run: a
 * real redis-server, three relay processes sharing rooms through it (`npm run signaling --
 * --redis`), a presenter (editor) and N viewers spread over the three, every member the app's
 * own relay provider and sealing in Node (viewers in four child processes: scaleWorkers.ts).
 *   - fan-out: for N = 2, 10, 50, 100, 200 viewers, the presenter moves the device 100 times
 *     (5 a second, as a drag streams); change → arrival at each viewer, p50/p99; the relay
 *     processes' CPU (from /proc) and RSS, Redis's memory for the room;
 *   - relay kill: 20 viewers, the process serving a third of them SIGKILLed while the presenter
 *     keeps moving: the time until every viewer is connected again and the changes any viewer
 *     lacks afterwards;
 *   - late join (scaleLateJoin.ts): the stream of a one-hour heavy session (7,200 document
 *     updates, 2 a second), raw and compacted: a new member's time to the presenter's state;
 *   - a capacity model from the per-message costs measured.
 * Writes docs/bench/scale.{json,md,svg} and the README block.
 */
import { once } from 'node:events';
import { writeFileSync } from 'node:fs';
import { cpus } from 'node:os';
import { Redis } from 'ioredis';
import WebSocket from 'ws';
import { inviteKeys, newInvite } from '../../app/shared/scene/invite.ts';
import { setOccluder } from '../../app/shared/scene/sceneDoc.ts';
import { startSignalingProcess, type SignalingProcess } from '../support/signaling.ts';
import { startRedis } from '../support/redis.ts';
import { joinRelay, until } from '../support/relayClient.ts';
import { environment, linePlot, publishReport, table, writeBenchJson } from './benchSupport.ts';
import { lateJoinOnHourStream } from './scaleLateJoin.ts';
import { cpuOf, redisCpuOf, rssOf, startViewerWorkers } from './scaleWorkers.ts';

const log = (s: string) => process.stderr.write(`${s}\n`);
const now = () => performance.timeOrigin + performance.now();
const pct = (xs: number[], p: number) => {
  const s = [...xs].sort((a, b) => a - b);
  return s.length ? s[Math.min(s.length - 1, Math.floor((p / 100) * s.length))]! : NaN;
};
const wait = (ms: number) => new Promise((r) => setTimeout(r, ms)); // pacing the presenter's drag

const redis = await startRedis();
// Compaction within the bench's time: a snapshot trims entries older than 2 s (default 30 s), the
// keepalive that tells members the stream's length every 2 s (default 10 s).
const relayArgs = ['--redis', redis.url, '--trim-margin-ms', '2000', '--keepalive-ms', '2000'];
const relays: SignalingProcess[] = await Promise.all(
  [0, 1, 2].map(() => startSignalingProcess(relayArgs)),
);
const db = new Redis(redis.url);

const redisCpu = () => redisCpuOf(db);
// ---- viewer processes (scaleWorkers.ts) ----
const { workers, joinViewers, leaveViewers, states } = await startViewerWorkers(relays);

// ---- fan-out ----
const CHANGES = 100;
const fanout: {
  viewers: number;
  /** Whether the viewers share presence (every row but the last). */
  presence: boolean;
  p50Ms: number;
  p99Ms: number;
  maxMs: number;
  delivered: number;
  relayCpuPct: number[];
  clientCpuPct: number;
  /** The viewers' processes' CPU per arrival (decrypt, verify, apply, read the scene). */
  clientCpuMsPerArrival: number;
  settleMs: number;
  relayRssMiB: number[];
  redisRoomBytes: number;
}[] = [];
let perDeliveryCpuMs = 0,
  redisCpuPerPublishMs = 0;
// BENCH_QUICK=1: a smoke run of the script (two sizes, a shorter session), not the figures.
const QUICK = process.env.BENCH_QUICK === '1';
const HOUR_UPDATES = QUICK ? 720 : 7200;
const SIZES =
  process.env.BENCH_SIZES?.split(',').map(Number) ?? (QUICK ? [2, 10] : [2, 10, 50, 100, 200]);
// The last row: the largest N again with viewers that share no presence (what the tail is).
const RUNS = [...SIZES.map((n) => ({ n, presence: true })), { n: SIZES.at(-1)!, presence: false }];
for (const { n, presence } of RUNS) {
  const invite = await newInvite(relays[0]!.url);
  const presenter = await joinRelay({ ...invite, relays: relays.slice(1).map((r) => r.url) });
  await until(() => presenter.p.wsconnected, 15_000, 'presenter');
  setOccluder(presenter.doc, { visible: true, position: [0, 0, 0] }, 'p');
  await joinViewers(invite, n, presence);
  // Settle: the joins' presence and sync exchanges drain (a change reaching every viewer within
  // 300 ms, at most ten tries), so the figures are the session's, not its opening minute's.
  const settleStart = Date.now();
  for (let k = 1; k <= 10; k++) {
    const t = Date.now();
    setOccluder(presenter.doc, { position: [-k, 0, 0] }, 'p');
    for (;;) {
      const st = await states();
      if (st.every((x) => x.seqs.every((q) => q === -k))) break;
      if (Date.now() - t > 60_000) throw new Error(`N=${n}: viewers did not settle`);
      await wait(50);
    }
    if (Date.now() - t < 300) break;
  }
  const settleMs = Date.now() - settleStart;
  const cpu0 = relays.map((r) => cpuOf(r.proc.pid!));
  const ccpu0 = workers.map((w) => cpuOf(w.proc.pid!));
  const rcpu0 = await redisCpu();
  const t0 = now();
  const sent = new Map<number, number>();
  for (let s = 1; s <= CHANGES; s++) {
    sent.set(s, now());
    setOccluder(presenter.doc, { position: [s, 0, 0] }, 'p');
    await wait(200);
  }
  // Every viewer has the last change (the explicit signal), then the numbers.
  const t1 = Date.now();
  for (;;) {
    const st = await states();
    if (st.every((x) => x.seqs.every((q) => q === CHANGES))) break;
    if (Date.now() - t1 > 60_000) throw new Error(`N=${n}: viewers did not converge`);
    await wait(100);
  }
  const wall = (now() - t0) / 1000;
  // The arrivals, kept in the viewers' processes while the changes were measured.
  await Promise.all(workers.map((w) => w.ask({ type: 'collect' }, 'arrivals')));
  const cpu = relays.map((r, i) => (cpuOf(r.proc.pid!) - cpu0[i]!) / wall);
  const clientCpu = workers.reduce((a, w, i) => a + (cpuOf(w.proc.pid!) - ccpu0[i]!) / wall, 0);
  const rcpu = (await redisCpu()) - rcpu0;
  const lat = workers.flatMap((w) =>
    w.arrivals.filter((a) => sent.has(a.seq)).map((a) => a.t - sent.get(a.seq)!),
  );
  const room = (await inviteKeys(invite)).relayRoom;
  const roomBytes =
    ((await db.call('MEMORY', 'USAGE', `atrium:log:${room}`)) as number | null) ?? 0;
  const delivered = lat.length;
  fanout.push({
    viewers: n,
    presence,
    p50Ms: pct(lat, 50),
    p99Ms: pct(lat, 99),
    maxMs: Math.max(...lat),
    delivered,
    relayCpuPct: cpu.map((c) => c * 100),
    clientCpuPct: clientCpu * 100,
    clientCpuMsPerArrival: ((clientCpu * wall) / Math.max(1, delivered)) * 1000,
    settleMs,
    relayRssMiB: relays.map((r) => rssOf(r.proc.pid!)),
    redisRoomBytes: roomBytes,
  });
  // Per-message costs at the largest N (with presence): relay CPU per delivery, Redis per change.
  if (presence)
    perDeliveryCpuMs = ((cpu.reduce((a, b) => a + b, 0) * wall) / Math.max(1, delivered)) * 1000;
  if (presence) redisCpuPerPublishMs = (rcpu / CHANGES) * 1000;
  log(
    `N=${n}: p50 ${pct(lat, 50).toFixed(1)} ms, p99 ${pct(lat, 99).toFixed(1)} ms, relay CPU ${cpu.map((c) => (c * 100).toFixed(0)).join('/')} %`,
  );
  await leaveViewers();
  presenter.leave();
}

// ---- the relay path alone: raw sockets in the relay room that open nothing ----
// The presenter's document frames (kind byte 2) counted in order at each listener: the k-th is
// change k. What the relays and Redis add, without 200 clients' AES-GCM and Ed25519 on the
// same two cores.
let relayPath: { listeners: number; p50Ms: number; p99Ms: number; maxMs: number };
/** The sizes of the presenter's sealed document frames as they arrive (the network's figure). */
const frameBytes: number[] = [];
{
  const n = SIZES.at(-1)!;
  const invite = await newInvite(relays[0]!.url);
  const room = (await inviteKeys(invite)).relayRoom;
  const presenter = await joinRelay({ ...invite, relays: relays.slice(1).map((r) => r.url) });
  await until(() => presenter.p.wsconnected, 15_000, 'presenter');
  const arrivals: number[][] = [];
  const sockets = await Promise.all(
    Array.from({ length: n }, async (_, i) => {
      const ws = new WebSocket(`${relays[i % 3]!.url}/relay/${room}`);
      const seen: number[] = [];
      arrivals.push(seen);
      ws.on('message', (d: Buffer) => {
        if (d[0] === 1 && d[1] === 2) {
          seen.push(now());
          frameBytes.push(d.length);
        }
      });
      ws.on('error', () => undefined);
      await once(ws, 'open');
      return ws;
    }),
  );
  await wait(1000); // the listeners' subscriptions in place on every process
  for (const a of arrivals) a.length = 0;
  const sent: number[] = [];
  for (let s = 1; s <= CHANGES; s++) {
    sent.push(now());
    setOccluder(presenter.doc, { visible: true, position: [s, 0, 0] }, 'p');
    await wait(200);
  }
  const t = Date.now();
  while (arrivals.some((a) => a.length < CHANGES) && Date.now() - t < 30_000) await wait(50);
  const lat = arrivals.flatMap((a) => a.slice(0, CHANGES).map((t1, k) => t1 - sent[k]!));
  relayPath = { listeners: n, p50Ms: pct(lat, 50), p99Ms: pct(lat, 99), maxMs: Math.max(...lat) };
  log(
    `relay path, ${n} raw listeners: p50 ${relayPath.p50Ms.toFixed(1)} ms, p99 ${relayPath.p99Ms.toFixed(1)} ms`,
  );
  for (const ws of sockets) ws.terminate();
  presenter.leave();
}

// ---- a relay process killed mid-session ----
let relayKill: { viewers: number; onKilled: number; reconnectMs: number; lostUpdates: number };
{
  const invite = await newInvite(relays[0]!.url);
  const presenter = await joinRelay({ ...invite, relays: relays.slice(1).map((r) => r.url) });
  await until(() => presenter.p.wsconnected, 15_000, 'presenter');
  setOccluder(presenter.doc, { visible: true, position: [0, 0, 0] }, 'p');
  const n = 21;
  await joinViewers(invite, n);
  const victim = relays[2]!;
  const killedAt = Date.now();
  victim.proc.kill('SIGKILL');
  await once(victim.proc, 'exit');
  for (let s = 1; s <= 20; s++) {
    setOccluder(presenter.doc, { position: [s, 0, 0] }, 'p');
    await wait(100);
  }
  let reconnectMs = NaN;
  for (;;) {
    const st = await states();
    if (st.reduce((a, x) => a + x.connected, 0) === n) {
      reconnectMs = Date.now() - killedAt;
      break;
    }
    if (Date.now() - killedAt > 30_000) break;
    await wait(50);
  }
  // Wait for convergence (bounded), then count what is missing.
  const t1 = Date.now();
  let lost = 0;
  for (;;) {
    const st = await states();
    lost = st.flatMap((x) => x.seqs).filter((q) => q !== 20).length;
    if (lost === 0 || Date.now() - t1 > 15_000) break;
    await wait(100);
  }
  relayKill = { viewers: n, onKilled: n / 3, reconnectMs, lostUpdates: lost };
  log(`relay kill: reconnect ${reconnectMs} ms, ${lost} viewers missing updates`);
  await leaveViewers();
  presenter.leave();
  relays[2] = await startSignalingProcess(relayArgs);
}

// ---- late join on a one-hour session's stream (scaleLateJoin.ts) ----
const lateJoin = await lateJoinOnHourStream(relays[0]!, db, HOUR_UPDATES);

// ---- capacity model ----
const redisInfo = await db.info('memory');
const withPresence = fanout.filter((f) => f.presence);
const top = withPresence.at(-1)!;
const quiet = fanout.at(-1)!;
const env = environment('–', 'none (Node clients, no rendering)');
const cpuBudget = 0.7; // of one core per relay process, leaving headroom
const rate = 5; // changes per second a presenter streams (a drag)
const viewersPerProcess = Math.floor((cpuBudget * 1000) / (rate * perDeliveryCpuMs));
const redisPublishesPerSecond = Math.floor(
  (cpuBudget * 1000) / Math.max(redisCpuPerPublishMs, 1e-3),
);
const bytesPerFrame = Math.round(
  frameBytes.reduce((a, b) => a + b, 0) / Math.max(1, frameBytes.length),
);

const result = {
  environment: env,
  fanout,
  targetP99At200: `≤ 3 × p99 at 2 (${(3 * fanout[0]!.p99Ms).toFixed(1)} ms)`,
  relayPath,
  relayKill,
  lateJoin,
  lateJoinMs: lateJoin[0]!.lateJoinMs,
  costs: { relayCpuMsPerDelivery: perDeliveryCpuMs, redisCpuMsPerPublish: redisCpuPerPublishMs },
  capacity: { viewersPerProcessAt5Hz: viewersPerProcess, redisPublishesPerSecond },
};
writeBenchJson('scale', result, 1);
writeFileSync(
  'docs/bench/scale.svg',
  linePlot(
    'Change → arrival latency through 3 relay processes on Redis',
    'viewers',
    'ms',
    [
      {
        name: 'p50',
        color: '#2b6cb0',
        points: withPresence.map((f) => ({ x: f.viewers, y: f.p50Ms })),
      },
      {
        name: 'p99',
        color: '#c53030',
        points: withPresence.map((f) => ({ x: f.viewers, y: f.p99Ms })),
      },
    ],
    { logX: true },
  ),
);
const fanTable = table(
  [
    'viewers',
    'p50 (ms)',
    'p99 (ms)',
    'max (ms)',
    'arrivals',
    'relay CPU % (3 processes)',
    'clients CPU % (4 processes)',
    'clients CPU per arrival (ms)',
    'relay RSS MiB',
    'Redis bytes (room stream)',
    'settled after (ms)',
  ],
  fanout.map((f) => [
    f.presence ? f.viewers : `${f.viewers} (viewers share no presence)`,
    f.p50Ms,
    f.p99Ms,
    f.maxMs,
    f.delivered,
    f.relayCpuPct.map((c) => c.toFixed(0)).join(' / '),
    Math.round(f.clientCpuPct),
    f.clientCpuMsPerArrival,
    f.relayRssMiB.map((r) => r.toFixed(0)).join(' / '),
    f.redisRoomBytes,
    f.settleMs,
  ]),
);
const md = [
  '# Scale: the blind relay on Redis (`npm run bench:scale`)',
  '',
  `Machine: ${env.machine}; Node ${env.node}; redis-server 7 (Debian), append-only; ${env.date.slice(0, 10)}. One presenter (editor) and N viewers, all the app's relay provider and sealing in Node, viewers in ${workers.length} processes, spread round-robin over 3 relay processes; every process — Redis, the relays, the clients — on the same ${cpus().length} cores.`,
  '',
  '## Fan-out',
  '',
  fanTable,
  '',
  `Target: p99 at 200 ≤ 3 × p99 at 2 = ${(3 * fanout[0]!.p99Ms).toFixed(1)} ms; measured ${top.p99Ms.toFixed(1)} ms (${top.p99Ms <= 3 * fanout[0]!.p99Ms ? 'met' : 'not met'}). Latency is measured after the joins have settled (a change reaching every viewer within 300 ms; the column says how long that took): the first seconds after ${top.viewers} members join are their presence and sync exchanges, not the session. The last row is the same N with viewers that share no presence: p99 ${quiet.p99Ms.toFixed(1)} ms. In a room this large a viewer's presence is sealed as audience presence, which only editors open, and each viewer tells its relay it takes none, so the relays keep the other viewers' renewals from it (before audience presence every viewer opened every other's renewal every 15 s — O(n²) frames); what is left between the two rows is the editors' opening of ${top.viewers} viewers' renewals. The relay path alone (below) stays flat. The relays' CPU stays low at every N; what grows is the clients' (each viewer opens and verifies every frame: AES-GCM and an Ed25519 signature per document update), here all on the same ${cpus().length} cores as the relays and Redis. Each arrival cost the viewers' processes ${top.clientCpuMsPerArrival.toFixed(3)} ms of CPU at ${top.viewers}, so one change costs them ${(top.viewers * top.clientCpuMsPerArrival).toFixed(0)} ms of CPU: on ${cpus().length} cores the last viewers of every change wait at least ${((top.viewers * top.clientCpuMsPerArrival) / cpus().length).toFixed(0)} ms behind the others' checks — a queue this machine makes, which viewers on machines of their own do not share (each pays its ${top.clientCpuMsPerArrival.toFixed(2)} ms once).`,
  '',
  '## The relay path alone',
  '',
  table(
    ['raw listeners (open nothing)', 'p50 (ms)', 'p99 (ms)', 'max (ms)'],
    [[relayPath.listeners, relayPath.p50Ms, relayPath.p99Ms, relayPath.maxMs]],
  ),
  '',
  `The same presenter and changes, received by ${relayPath.listeners} plain sockets in the relay room spread over the three processes, which only timestamp the presenter's sealed document frames: what the relays and Redis cost, without the viewers' decryption and signature checks.`,
  '',
  '## A relay process killed (SIGKILL) mid-session',
  '',
  table(
    [
      'viewers',
      'on the killed process',
      'all connected again after (ms)',
      'viewers missing an update after',
    ],
    [[relayKill.viewers, relayKill.onKilled, relayKill.reconnectMs, relayKill.lostUpdates]],
  ),
  '',
  "Targets: reconnect ≤ 5 s, 0 lost. Members fail over to the invite's further relays (y-websocket's backoff, at most 4 s) and catch up from the room's stream; the presenter kept moving the device throughout.",
  '',
  '## Late join on a one-hour heavy session',
  '',
  table(
    ['stream', 'entries', 'late join (ms)'],
    lateJoin.map((l) => [l.case, l.streamEntries, l.lateJoinMs]),
  ),
  '',
  '## Capacity model',
  '',
  `From the costs measured at ${top.viewers} viewers: the relay processes spent **${perDeliveryCpuMs.toFixed(3)} ms of CPU per change delivered** to a member, Redis **${redisCpuPerPublishMs.toFixed(3)} ms per change** — each the process's whole CPU over the measured window divided by the changes, so it includes the viewers' presence renewals, keepalives and the stream's length queries (an upper bound on a change's own cost). At ${rate} changes a second (a drag streaming) and ${cpuBudget * 100} % of a core per relay process, one process serves about **${viewersPerProcess} viewers** in total (rooms × viewers per room); one Redis instance about **${redisPublishesPerSecond} changes a second** across all rooms (each reaching every process with members, so its cost grows with processes per room, not viewers). The next limits: a relay process's CPU on fan-out first (it grows with viewers × rate), then its network (a device move is a ${bytesPerFrame}-byte sealed frame, measured: ${viewersPerProcess} viewers × ${rate}/s ≈ ${((viewersPerProcess * rate * bytesPerFrame) / 1e6).toFixed(1)} MB/s out), then Redis's single thread (used_memory now ${(Number(redisInfo.match(/used_memory:(\d+)/)?.[1] ?? 0) / 2 ** 20).toFixed(1)} MiB; a room's stream is capped at 20,000 entries and compacted by its editors).`,
  '',
].join('\n');
publishReport('scale', md, [
  `Relay on Redis (\`npm run bench:scale\`, ${env.machine}; 3 relay processes, Redis and all clients on the same machine): change → arrival p99 ${fanout[0]!.p99Ms.toFixed(1)} ms at 2 viewers, ${top.p99Ms.toFixed(1)} ms at ${top.viewers} (${relayPath.p99Ms.toFixed(1)} ms for the relay path alone: ${relayPath.listeners} sockets that open nothing); a relay killed mid-session: every viewer back in ${relayKill.reconnectMs} ms, ${relayKill.lostUpdates} missing an update; late join on a one-hour session: ${lateJoin.map((l) => `${l.lateJoinMs.toFixed(0)} ms (${l.case}, ${l.streamEntries} entries)`).join(', ')}. Details and the capacity model: [docs/bench/scale.md](docs/bench/scale.md).`,
  '',
  fanTable,
  '',
  '![Latency against viewers](docs/bench/scale.svg)',
]);

for (const w of workers) w.proc.kill();
for (const r of relays) r.stop();
db.disconnect();
await redis.remove();
process.exit(0);
