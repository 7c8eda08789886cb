/**
 * npm run bench:sync — what collaboration costs, measured between separate Chromium processes
 * through the real signaling server process on loopback:
 * - latency from a change on one peer to its arrival on another (p50/p95/p99 over ≥ 1,000
 *   changes), WebRTC direct and through the relay;
 * - phase skew between two playing peers, one with a clock deliberately 250 ms wrong;
 * - bytes per change (the Yjs update and the provider's framing);
 * - document growth over a simulated hour of heavy interaction by three users (in Node, same
 *   writers);
 * - convergence latency (a change reaching every other peer) with 8 peers over that with 2.
 * The pages load a coarse phantom in a small view, so SwiftShader's frames (a CPU renderer on
 * two cores) do not stand between a message and its handler.
 * Writes docs/bench/sync.json and .md and the README summary.
 */
import type { ProbeWindow } from '../../app/renderer/probe/probeTypes.ts';
import { rmSync } from 'node:fs';
import { cpus } from 'node:os';
import type { Browser, Page } from 'playwright-core';
import * as Y from 'yjs';
import { startStaticServer } from '../../scripts/staticServer.ts';
import { launchChromium, waitForApp, waitForResident } from '../support/browser.ts';
import { inviteFragment, newInvite } from '../../app/shared/scene/invite.ts';
import { writePhantom } from '../../preprocess/writePhantom.ts';
import { centeredGrid } from '../../app/shared/phantom/phantom.ts';
import {
  addComment,
  setChannel,
  setClipPlanes,
  setOccluder,
  setPlayback,
} from '../../app/shared/scene/sceneDoc.ts';
import { FRAME_OVERHEAD } from '../../app/shared/trust/frames.ts';
import { environment, publishReport, table, targetsLine, writeBenchJson } from './benchSupport.ts';
import { startSignalingProcess } from '../support/signaling.ts';
import { ensureWebBuild } from '../../scripts/webBuild.ts';

const CHANGES = Number(process.env.SYNC_CHANGES ?? 1000);
const pct = (xs: number[], p: number) => {
  const s = [...xs].sort((a, b) => a - b);
  return s[Math.min(s.length - 1, Math.floor((p / 100) * s.length))]!;
};
const stats = (xs: number[]) => ({
  p50: pct(xs, 50),
  p95: pct(xs, 95),
  p99: pct(xs, 99),
  n: xs.length,
});

// ---- setup: the built app, a coarse phantom, the signaling server process ----
await ensureWebBuild((s) => process.stderr.write(`${s}\n`));
const studyDir = '.cache/bench-sync-phantom';
rmSync(studyDir, { recursive: true, force: true });
await writePhantom(studyDir, {
  mrGrid: centeredGrid([43, 29, 25], [5.9, 5.9, 6], [5, 8, 10]),
  usGrid: centeredGrid([40, 52, 36], [4, 4, 4], [5, 8, 10]),
});
const signaling = await startSignalingProcess();
const signalUrl = signaling.url;
const web = await startStaticServer({ webRoot: 'dist/web', studyDir });
const browsers: Browser[] = [];

async function peers(
  n: number,
  transport: string,
  skews: number[] = [],
  extra: string | ((i: number) => string) = '',
): Promise<Page[]> {
  const invite = await newInvite(signalUrl);
  const pages = await Promise.all(
    Array.from({ length: n }, async (_, i) => {
      const b = await launchChromium();
      browsers.push(b);
      const p = await b.newPage({ viewport: { width: 520, height: 320 } });
      await p.goto(
        `${web.url}?probe=1&dpr=1&transport=${transport}&clockSkewMs=${skews[i] ?? 0}${typeof extra === 'string' ? extra : extra(i)}#${inviteFragment(invite)}`,
      );
      const r = await waitForApp(p);
      if (!r.ready) throw new Error(`peer ${i}: ${r.error}`);
      await waitForResident(p);
      return p;
    }),
  );
  const want = transport === 'relay' ? 0 : n - 1;
  for (const p of pages)
    await p.waitForFunction(
      ([k, relay]) => {
        const c = (window as unknown as ProbeWindow).__atrium.collab();
        return relay
          ? c.status.relayConnected && c.status.participants >= k + 1
          : c.status.directPeers >= k;
      },
      [transport === 'relay' ? n - 1 : want, transport === 'relay'] as const,
      { timeout: 120_000 },
    );
  return pages;
}
async function closeAll() {
  await Promise.all(browsers.splice(0).map((b) => b.close()));
}

/** Changes written on pages[0] at `gapMs` spacing; per change, when each other page had it. */
async function run(pages: Page[], n: number, gapMs: number, base: number) {
  for (const p of pages)
    await p.evaluate(() => (window as unknown as ProbeWindow).__atrium.arrivals());
  const sent = await pages[0]!.evaluate(
    async ([count, gap, first]) => {
      const a = (window as unknown as ProbeWindow).__atrium;
      const out: { i: number; t: number; bytes: number }[] = [];
      for (let k = 0; k < count; k++) {
        const i = first + k;
        const t = a.clocks().wall;
        out.push({ i, t, bytes: a.benchWrite(i) });
        await new Promise((r) => setTimeout(r, gap));
      }
      return out;
    },
    [n, gapMs, base] as const,
  );
  // Let the last ones land: wait until every page saw the last value.
  const last = base + n - 1;
  for (const p of pages.slice(1))
    await p.waitForFunction(
      (v) => (window as unknown as ProbeWindow).__atrium.collab().devicePosition[0] === v,
      last,
      { timeout: 60_000 },
    );
  const arrivals = await Promise.all(
    pages
      .slice(1)
      .map((p) => p.evaluate(() => (window as unknown as ProbeWindow).__atrium.arrivals())),
  );
  const first = arrivals.map((list) => {
    const m = new Map<number, number>();
    for (const [v, t] of list) if (!m.has(v)) m.set(v, t);
    return m;
  });
  const perPeer: number[] = [];
  const allPeers: number[] = [];
  for (const s of sent) {
    const ts = first.map((m) => m.get(s.i));
    if (ts.some((t) => t === undefined)) continue; // overwritten before it was seen (batched)
    const lat = ts.map((t) => t! - s.t);
    perPeer.push(...lat);
    allPeers.push(Math.max(...lat));
  }
  return {
    perPeer,
    allPeers,
    bytes: sent.map((s) => s.bytes),
    delivered: allPeers.length,
    sent: sent.length,
  };
}

const result: Record<string, unknown> = {};
const version = await (async () => {
  const b = await launchChromium();
  const v = b.version();
  await b.close();
  return v;
})();

// ---- latency and skew, two peers, WebRTC ----
let renderer = '';
{
  const pages = await peers(2, 'direct', [0, 250]);
  renderer = await pages[0]!.evaluate(
    () => (window as unknown as ProbeWindow).__atrium.snapshot().renderer,
  );
  await run(pages, 50, 5, 100_000 - 60_000); // warm-up
  const r = await run(pages, CHANGES, 10, 1);
  result.latencyMs = stats(r.perPeer);
  result.delivered = { sent: r.sent, measured: r.delivered };
  const meanBytes = r.bytes.reduce((a, b) => a + b, 0) / r.bytes.length;
  // y-webrtc frames an update as varUint(sync) varUint(update) varUint8Array(update).
  const framing = 2 + (meanBytes < 128 ? 1 : 2);
  result.bytesPerChange = meanBytes + framing;
  result.updateBytesPerChange = meanBytes;
  // Phase skew while playing: the session clocks of the two, read at one wall instant (one
  // machine, one wall clock); the second peer's own clock runs 250 ms ahead.
  await pages[0]!.getByRole('button', { name: 'Play', exact: true }).click();
  for (const p of pages)
    await p.waitForFunction(
      () => (window as unknown as ProbeWindow).__atrium.collab().scene.playback.playing,
    );
  // Whichever of the two follows the other's clock has its best-of-8 estimate.
  await Promise.race(
    pages.map((p) =>
      p.waitForFunction(
        () => {
          const c = (window as unknown as ProbeWindow).__atrium.collab();
          return c.clock.status === 'synced' && c.clock.samples >= 8;
        },
        null,
        { timeout: 60_000 },
      ),
    ),
  );
  const clocks = (p: Page) =>
    p.evaluate(() => (window as unknown as ProbeWindow).__atrium.clocks());
  const skews: number[] = [];
  const phaseSkews: number[] = [];
  const bpm = await pages[0]!.evaluate(
    () => (window as unknown as ProbeWindow).__atrium.collab().scene.playback.bpm,
  );
  const phasesPerMs = ((bpm / 60) * 20) / 1000;
  for (let i = 0; i < 40; i++) {
    const [ca, cb] = await Promise.all([clocks(pages[0]!), clocks(pages[1]!)]);
    const dSession = ca.session - ca.wall - (cb.session - cb.wall);
    skews.push(Math.abs(dSession));
    // The phase each showed, brought to one wall instant: the difference in ms of the cycle.
    const posB = cb.position + (ca.wall - cb.wall) * phasesPerMs;
    let d = ca.position - posB;
    d = ((d + 10) % 20) - 10;
    phaseSkews.push(Math.abs(d) / phasesPerMs);
    // Next reading at another phase: wait until the heart has moved on by half a phase.
    await pages[0]!.waitForFunction((from) => {
      const pos = (window as unknown as ProbeWindow).__atrium.clocks().position;
      return Math.abs(pos - from) >= 0.5;
    }, ca.position);
  }
  result.phaseSkewMs = pct(phaseSkews, 50);
  result.phaseSkewDetail = {
    median: pct(phaseSkews, 50),
    p95: pct(phaseSkews, 95),
    sessionClockMedianMs: pct(skews, 50),
    samples: skews.length,
    injectedClockErrorMs: 250,
  };
  await pages[0]!.getByRole('button', { name: 'Pause' }).click();
  await closeAll();
}

// ---- latency through the relay ----
{
  const pages = await peers(2, 'relay');
  await run(pages, 50, 5, 100_000 - 60_000);
  const r = await run(pages, Math.min(CHANGES, 500), 10, 1);
  result.relayLatencyMs = stats(r.perPeer);
  await closeAll();
}

// ---- convergence: 2 peers vs 8 ----
const convergence: Record<string, ReturnType<typeof stats>> = {};
for (const n of [2, 8]) {
  const pages = await peers(n, 'direct');
  await run(pages, 30, 20, 100_000 - 60_000);
  const r = await run(pages, 200, 25, 1);
  convergence[n] = stats(r.allPeers);
  await closeAll();
}
result.convergenceMs = convergence;
// The same without local persistence (IndexedDB writes per update, in eight browsers sharing two
// cores): how much of the ratio is the machine rather than the protocol.
const bare: Record<string, ReturnType<typeof stats>> = {};
for (const n of [2, 8]) {
  const pages = await peers(n, 'direct', [], '&persist=0');
  await run(pages, 30, 20, 100_000 - 60_000);
  const r = await run(pages, 200, 25, 1);
  bare[n] = stats(r.allPeers);
  await closeAll();
}
result.convergenceWithoutPersistenceMs = bare;
// The crowd without its pictures: the sender and one receiver render, the other six peers join
// the same session with no canvas drawn (?render=0), so the 8-peer figure shows the sync layer
// rather than eight software renderers on two cores. Persistence off, as the row above.
{
  const pages = await peers(8, 'direct', [], (i) => `&persist=0${i >= 2 ? '&render=0' : ''}`);
  await run(pages, 30, 20, 100_000 - 60_000);
  const r = await run(pages, 200, 25, 1);
  result.convergenceCrowdNotRenderingMs = stats(r.allPeers);
  await closeAll();
}
result.eightOverTwoCrowdNotRendering =
  (result.convergenceCrowdNotRenderingMs as ReturnType<typeof stats>).p50 / bare[2]!.p50;
result.eightOverTwoWithoutPersistence = bare[8]!.p50 / bare[2]!.p50;
result.eightOverTwo = convergence[8]!.p50 / convergence[2]!.p50;
result.eightOverTwoP95 = convergence[8]!.p95 / convergence[2]!.p95;

// ---- document growth over a simulated hour (Node, the same writers) ----
{
  let seed = 7;
  const rand = () => (seed = (seed * 1103515245 + 12345) >>> 0) / 2 ** 32;
  const docs = [new Y.Doc(), new Y.Doc(), new Y.Doc()];
  for (const d of docs)
    d.on('update', (u: Uint8Array, origin: unknown) => {
      if (origin === 'net') return;
      for (const o of docs) if (o !== d) Y.applyUpdate(o, u, 'net');
    });
  const size = () => Y.encodeStateAsUpdate(docs[0]!).length;
  const start = size();
  let commentBytes = 0;
  const perMinute = {
    deviceCommits: 30,
    tableChanges: 6,
    playback: 4,
    clip: 2,
    commentsPerHour: 20,
  };
  const ops: number[] = [];
  for (let minute = 0; minute < 60; minute++) {
    for (let k = 0; k < perMinute.deviceCommits; k++) {
      const d = docs[Math.floor(rand() * 3)]!;
      setOccluder(
        d,
        {
          position: [rand() * 40, rand() * 40, rand() * 40],
          rotation: [rand(), rand(), rand(), 1],
        },
        'u',
      );
    }
    for (let k = 0; k < perMinute.tableChanges; k++)
      setChannel(
        docs[Math.floor(rand() * 3)]!,
        'mr',
        {
          blend: Math.round(rand() * 20) / 20,
          points: [
            { x: 0, r: 0, g: 0, b: 0, a: 0 },
            { x: rand(), r: 1, g: 0.8, b: 0.7, a: rand() * 0.3 },
            { x: 1, r: 1, g: 1, b: 1, a: 0.3 },
          ],
        },
        'u',
      );
    for (let k = 0; k < perMinute.playback; k++)
      setPlayback(
        docs[Math.floor(rand() * 3)]!,
        {
          playing: rand() < 0.5,
          phaseAtAnchor: rand() * 20,
          anchorTime: 1.8e12 + minute * 60_000 + k,
        },
        'u',
      );
    for (let k = 0; k < perMinute.clip; k++)
      setClipPlanes(
        docs[Math.floor(rand() * 3)]!,
        rand() < 0.5 ? [] : [[rand() - 0.5, rand() - 0.5, 1, rand() * -20]],
        'u',
      );
    if (minute % 3 === 0) {
      const text = 'Septal rim at this phase looks adequate; check the aortic rim next. '
        .repeat(2)
        .slice(0, 120);
      commentBytes += text.length;
      addComment(
        docs[0]!,
        {
          author: 'Dr Able',
          text,
          time: 1.8e12 + minute * 60_000,
          phase: rand() * 20,
          anchor: [rand(), rand(), rand()],
          camera: null,
          parent: null,
        },
        'u',
      );
    }
    ops.push(size());
  }
  const grown = size() - start;
  result.docGrowthBytesPerMinute = grown / 60;
  result.docGrowthDetail = {
    startBytes: start,
    endBytes: size(),
    commentTextBytes: commentBytes,
    growthExcludingCommentTextBytesPerMinute: (grown - commentBytes) / 60,
    writesPerMinute: perMinute,
    users: 3,
  };
}

const env = environment(version, renderer);
result.environment = {
  ...env,
  transport:
    'loopback, WebRTC data channels without STUN/TURN (host candidates), y-websocket relay in the signaling process',
};
writeBenchJson('sync', result);

const L = result.latencyMs as ReturnType<typeof stats>;
const R = result.relayLatencyMs as ReturnType<typeof stats>;
// Each target once: its row's target column and the count of those not met are read from here.
const targets = [
  { what: 'the p99 of change → arrival', value: L.p99, max: 5 },
  { what: 'phase skew', value: result.phaseSkewMs as number, max: 2 },
  { what: 'document growth', value: result.docGrowthBytesPerMinute as number, max: 1024 },
  { what: '8-over-2 convergence', value: result.eightOverTwo as number, max: 2 },
  {
    what: '8-over-2 convergence with six not rendering',
    value: result.eightOverTwoCrowdNotRendering as number,
    max: 2,
  },
];
const [p99T, skewT, growthT, ratioT, crowdT] = targets.map((t) => `≤ ${t.max}`);
const unmetLine = targetsLine(targets.map((t) => ({ what: t.what, met: t.value <= t.max })));
const bytes = result.bytesPerChange as number;
const rows: (string | number)[][] = [
  [
    'change → arrival, WebRTC, p50 / p95 / p99 (ms)',
    `${L.p50.toFixed(2)} / ${L.p95.toFixed(2)} / ${L.p99.toFixed(2)} (n = ${L.n})`,
    `p99 ${p99T}`,
  ],
  [
    'change → arrival, relay, p50 / p95 / p99 (ms)',
    `${R.p50.toFixed(2)} / ${R.p95.toFixed(2)} / ${R.p99.toFixed(2)} (n = ${R.n})`,
    '—',
  ],
  [
    'phase skew while playing (ms, median of 40)',
    (result.phaseSkewMs as number).toFixed(2),
    skewT!,
  ],
  [
    `bytes per change: update + framing / sealed frame (+ ${FRAME_OVERHEAD}: header, nonce, tag, flags, signature)`,
    `${bytes.toFixed(1)} / ${(bytes + FRAME_OVERHEAD).toFixed(1)}`,
    '—',
  ],
  [
    'document growth, 3 users, heavy hour (bytes/min)',
    (result.docGrowthBytesPerMinute as number).toFixed(0),
    growthT!,
  ],
  ['convergence 8 peers / 2 peers (p50)', (result.eightOverTwo as number).toFixed(2), ratioT!],
  [
    'the same, six of the eight not rendering, no persistence (p50)',
    (result.eightOverTwoCrowdNotRendering as number).toFixed(2),
    crowdT!,
  ],
];
/** Convergence latency by peer count (or case): one row each. */
const convergenceTable = (byPeers: Record<string, ReturnType<typeof stats>>) =>
  table(
    ['peers', 'p50 (ms)', 'p95 (ms)', 'p99 (ms)', 'n'],
    Object.entries(byPeers).map(([n, s]) => [n, s.p50, s.p95, s.p99, s.n]),
  );
const md = [
  '# Sync benchmark',
  '',
  `Written by \`npm run bench:sync\` on ${env.machine}; ${env.browser}; ${env.renderer}; ${env.date}.`,
  `Transport: ${(result.environment as { transport: string }).transport}.`,
  '',
  table(['measure', 'result', 'target'], rows),
  '',
  unmetLine,
  '',
  '## Convergence (a change on one peer until every other peer has it)',
  '',
  convergenceTable(convergence),
  '',
  'Without local persistence (`?persist=0`), same machine:',
  '',
  convergenceTable(bare),
  '',
  `8 / 2 without persistence: ${(result.eightOverTwoWithoutPersistence as number).toFixed(2)}. Eight Chromium processes share ${cpus().length} cores here.`,
  '',
  'Eight peers of which six draw nothing (`?render=0`: the session, its document and its WebRTC links, no canvas drawn), without persistence — the sync layer rather than eight software renderers:',
  '',
  convergenceTable({
    '8 (6 not rendering)': result.convergenceCrowdNotRenderingMs as ReturnType<typeof stats>,
  }),
  `8 (6 not rendering) / 2: ${(result.eightOverTwoCrowdNotRendering as number).toFixed(2)}.`,
  '',
  '## Document growth',
  '',
  '```json',
  JSON.stringify(result.docGrowthDetail, null, 2),
  '```',
  '',
  'Latency is measured from the moment the writer calls the document writer to the moment the',
  "other page's document emits the update, both read from one calibrated wall clock (one machine).",
  `Bytes per change count the Yjs update and y-webrtc's framing, then the sealed frame as sent (FRAME_OVERHEAD, ${FRAME_OVERHEAD} bytes more: app/shared/trust/frames.ts); DTLS/SCTP headers are not included.`,
  '',
].join('\n');
publishReport('sync', md, [
  `Measured by \`npm run bench:sync\` on ${env.machine}, ${env.browser}, separate browser processes on loopback.`,
  '',
  table(['measure', 'result', 'target'], rows),
  '',
  unmetLine,
  '',
  'Full tables: [docs/bench/sync.md](docs/bench/sync.md).',
]);
await web.close();
signaling.stop();
