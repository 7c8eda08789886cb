/**
 * npm run bench:transfer — the study travelling with the session: the demo study (as shipped)
 * fetched by a peer that does not have it from one that does, between separate Chromium
 * processes through the real signaling server on loopback:
 * - over WebRTC, unthrottled;
 * - over WebRTC with both pages throttled to 100 Mbit/s by the DevTools protocol
 *   (Network.emulateNetworkConditions);
 * - through the blind relay (the fetching page's WebRTC cannot connect: TURN-only with no TURN
 *   server, as behind a firewall), which the transfer paces under the relay's per-member rate.
 * For each: bytes, seconds from the click to every file verified, seconds to the first image,
 * verified (every file against the manifest, the manifest against the invite), and the latency
 * of the session's own messages (a device edit every 50 ms) while the transfer runs, against the
 * same after it: what backpressure keeps for the session.
 * Writes docs/bench/transfer.{json,md} and the README summary.
 */
import type { ProbeWindow } from '../../app/renderer/probe/probeTypes.ts';
import type { Browser, Page } from 'playwright-core';
import {
  RELAY_BYTES_PER_SECOND,
  RELAY_STUDY_BYTES_PER_SECOND,
} from '../../app/shared/schema/limits.ts';
import { openStudy } from '../../app/shared/study/reader.ts';
import { ensureDemoStudy } from '../../scripts/demoStudy.ts';
import { dirSource } from '../../preprocess/studyFs.ts';
import { startStaticServer } from '../../scripts/staticServer.ts';
import { callProbe, launchChromium, waitForApp, waitForResident } from '../support/browser.ts';
import { startSignalingProcess } from '../support/signaling.ts';
import { environment, publishReport, table, writeBenchJson } from './benchSupport.ts';
import { ensureWebBuild } from '../../scripts/webBuild.ts';

await ensureWebBuild((s) => process.stderr.write(`${s}\n`));
const studyDir = await ensureDemoStudy((s) => process.stderr.write(`${s}\n`));
const identity = (await openStudy(dirSource(studyDir))).identity;
const signaling = await startSignalingProcess();
const web = await startStaticServer({ webRoot: 'dist/web', studyDir });
const browsers: Browser[] = [];
type Transfer = ReturnType<ProbeWindow['__atrium']['studyTransfer']>;
const transferOf = (p: Page) => callProbe<Transfer>(p, 'studyTransfer');
const arrivals = (p: Page) => callProbe<[number, number][]>(p, 'arrivals');

const pct = (xs: number[], q: number) => {
  if (!xs.length) return NaN;
  const s = [...xs].sort((a, b) => a - b);
  return s[Math.min(s.length - 1, Math.floor(q * s.length))]!;
};

async function open(query: string, hash: string, big = false): Promise<Page> {
  const b = await launchChromium();
  browsers.push(b);
  // Small views (SwiftShader shares two cores); the screenshot's page is full size.
  const p = await b.newPage({
    viewport: big ? { width: 1280, height: 800 } : { width: 520, height: 320 },
  });
  await p.goto(`${web.url}?probe=1&dpr=1${query}${hash ? `#${hash}` : ''}`);
  return p;
}

async function throttle(p: Page, bitsPerSecond: number) {
  const cdp = await p.context().newCDPSession(p);
  await cdp.send('Network.enable');
  await cdp.send('Network.emulateNetworkConditions', {
    offline: false,
    latency: 0,
    downloadThroughput: bitsPerSecond / 8,
    uploadThroughput: bitsPerSecond / 8,
  });
}

/** A writes a device edit every 50 ms until `stop`; B's arrival of each, in ms. */
async function edits(a: Page, b: Page, first: number, count: number) {
  await arrivals(b);
  const sent = await a.evaluate(
    async ([n, base]) => {
      const x = (window as unknown as ProbeWindow).__atrium;
      const out: [number, number][] = [];
      for (let k = 0; k < n; k++) {
        out.push([base + k, x.clocks().wall]);
        x.benchWrite(base + k);
        await new Promise((r) => setTimeout(r, 50));
      }
      return out;
    },
    [count, first] as const,
  );
  await b.waitForFunction(
    (v) => (window as unknown as ProbeWindow).__atrium.collab().devicePosition[0] === v,
    first + count - 1,
    { timeout: 60_000 },
  );
  const got = new Map<number, number>();
  for (const [v, t] of await arrivals(b)) if (!got.has(v)) got.set(v, t);
  return sent.filter(([v]) => got.has(v)).map(([v, t]) => got.get(v)! - t);
}

interface Row {
  path: string;
  bytes: number;
  seconds: number;
  firstImageSeconds: number;
  megabytesPerSecond: number;
  verified: boolean;
  peersDropped: number;
  sessionLatencyDuringMs: { p50: number; p95: number; n: number };
  sessionLatencyAfterMs: { p50: number; p95: number; n: number };
}

async function scenario(
  path: string,
  o: { query?: string; bits?: number; shot?: string; fromServer?: boolean } = {},
): Promise<Row> {
  const { query: fetcherQuery = '', bits, shot } = o;
  const a = await open(`&signal=${encodeURIComponent(signaling.url)}`, '');
  if (!(await waitForApp(a)).ready) throw new Error('A did not open');
  await a.getByRole('button', { name: 'Start shared session' }).click();
  await a.waitForFunction(() =>
    (document.getElementById('session-editor-link') as HTMLInputElement).value.includes('study='),
  );
  const link = await a.locator('#session-editor-link').inputValue();
  await waitForResident(a);
  const hash = link.slice(link.indexOf('#') + 1);
  if (o.fromServer) return fromServer(path, a, await open(fetcherQuery, hash));
  const b = await open(`&study=local:${fetcherQuery}`, hash, !!shot);
  await b.locator('#study-fetch').waitFor();
  if (bits) await Promise.all([throttle(a, bits), throttle(b, bits)]);
  const t0 = Date.now();
  await b.locator('#study-fetch').click();
  await b.waitForFunction(() => (window as unknown as ProbeWindow).__atrium?.ready, null, {
    timeout: 600_000,
    polling: 20,
  });
  const firstImage = (Date.now() - t0) / 1000;
  if (shot) {
    // The Study section while the rest streams in (README): progress, rate, ETA, the setting.
    await b.waitForFunction(
      () => /s left/.test(document.getElementById('study-transfer')?.textContent ?? ''),
      null,
      { timeout: 60_000 },
    );
    await b.locator('section[aria-label="Study"]').screenshot({ path: shot });
  }
  // The session's own messages while the rest of the study streams in.
  const during: number[] = [];
  let k = 0;
  while ((await transferOf(b)).state !== 'done') {
    during.push(...(await edits(a, b, 20_000 + k * 40, 40)));
    k++;
  }
  const st = await transferOf(b);
  await waitForResident(b);
  const after = await edits(a, b, 60_000, 100);
  const verified =
    st.state === 'done' &&
    st.bytesDone === identity.bytes &&
    st.filesDone === st.files &&
    (await b.evaluate(() => (window as unknown as ProbeWindow).__atrium.study?.id)) === identity.id;
  await Promise.all(browsers.splice(0).map((x) => x.close()));
  return rowOf(path, {
    bytes: st.bytesDone,
    seconds: (st.doneAt! - t0) / 1000,
    firstImage,
    verified,
    dropped: st.dropped.length,
    during,
    after,
  });
}

/** One table row (printed as it is measured). */
function rowOf(
  path: string,
  r: {
    bytes: number;
    seconds: number;
    firstImage: number;
    verified: boolean;
    dropped: number;
    during: number[];
    after: number[];
  },
): Row {
  const lat = (xs: number[]) => ({ p50: pct(xs, 0.5), p95: pct(xs, 0.95), n: xs.length });
  const row: Row = {
    path,
    bytes: r.bytes,
    seconds: r.seconds,
    firstImageSeconds: r.firstImage,
    megabytesPerSecond: r.bytes / 1e6 / r.seconds,
    verified: r.verified,
    peersDropped: r.dropped,
    sessionLatencyDuringMs: lat(r.during),
    sessionLatencyAfterMs: lat(r.after),
  };
  console.log(JSON.stringify(row));
  return row;
}

/** The baseline: B has the study (from the web server) and loads it while the edits come. */
async function fromServer(path: string, a: Page, b: Page): Promise<Row> {
  const t0 = Date.now();
  if (!(await waitForApp(b)).ready) throw new Error('B did not open');
  const firstImage = (Date.now() - t0) / 1000;
  const during: number[] = [];
  const resident = () => b.evaluate(() => (window as unknown as ProbeWindow).__atrium.allResident);
  for (let k = 0; !(await resident()); k++)
    during.push(...(await edits(a, b, 20_000 + k * 40, 40)));
  const seconds = (Date.now() - t0) / 1000;
  // Verified as any load is: the reader checks every chunk's sha256, and a failure is an error.
  const verified = await b.evaluate(() => {
    const x = (window as unknown as ProbeWindow).__atrium;
    return x.allResident && x.error === null;
  });
  const after = await edits(a, b, 60_000, 100);
  await Promise.all(browsers.splice(0).map((x) => x.close()));
  const bytes = identity.bytes;
  return rowOf(path, { bytes, seconds, firstImage, verified, dropped: 0, during, after });
}

const version = await (async () => {
  const b = await launchChromium();
  const v = b.version();
  await b.close();
  return v;
})();
const rows: Row[] = [];
rows.push(await scenario('no transfer: the study loads from the web server', { fromServer: true }));
rows.push(await scenario('WebRTC, loopback (sender queue 256 KiB)'));
rows.push(
  await scenario('WebRTC, loopback, sender queue 64 KiB', { query: '&transferHighWaterKB=64' }),
);
rows.push(await scenario('WebRTC, 100 Mbit/s (DevTools throttling)', { bits: 100e6 }));
rows.push(
  await scenario('relay (WebRTC cannot connect)', {
    query: '&iceTransportPolicy=relay&relayAfterMs=1500',
    shot: 'docs/screenshot-transfer.png',
  }),
);
signaling.stop();
await web.close();

const env = environment(version, 'SwiftShader (WebGL2, CPU)');
const open1 = rows[1]!;
const throttled = rows[3]!;
const relayed = rows[4]!;
const result = {
  environment: env,
  study: { id: identity.id, bytes: identity.bytes },
  studyTransfer: rows.slice(1).map((r) => ({
    path: r.path,
    bytes: r.bytes,
    seconds: r.seconds,
    firstImageSeconds: r.firstImageSeconds,
    verified: r.verified,
  })),
  rows,
  notes: [
    open1.megabytesPerSecond < 12.5
      ? `Unthrottled, the transfer runs at ${open1.megabytesPerSecond.toFixed(1)} MB/s (${(open1.megabytesPerSecond * 8).toFixed(0)} Mbit/s), below 100 Mbit/s on this machine, so the throttled row (${throttled.megabytesPerSecond.toFixed(1)} MB/s) cannot show whether the throttle reaches WebRTC; at 100 Mbit/s the study's bytes alone take ${(identity.bytes / 12.5e6).toFixed(1)} s.`
      : `Unthrottled ${open1.megabytesPerSecond.toFixed(1)} MB/s; throttled to 100 Mbit/s ${throttled.megabytesPerSecond.toFixed(1)} MB/s.`,
    `The baseline row loads the same study from the web server (no transfer): what the session’s messages wait while a study loads at all (p50 ${rows[0]!.sessionLatencyDuringMs.p50.toFixed(0)} ms). From a peer it is p50 ${open1.sessionLatencyDuringMs.p50.toFixed(0)} ms with a 256 KiB sender queue and ${rows[2]!.sessionLatencyDuringMs.p50.toFixed(0)} ms with 64 KiB; the session's frames are opened in their own order, never behind pieces. Once the study is in, the session is back at p50 ${open1.sessionLatencyAfterMs.p50.toFixed(1)} ms.`,
    `The relay row is paced by the transfer itself at ${(RELAY_STUDY_BYTES_PER_SECOND / 2 ** 20).toFixed(2)} MiB/s, ${((100 * RELAY_STUDY_BYTES_PER_SECOND) / RELAY_BYTES_PER_SECOND).toFixed(0)} % of the relay’s per-member rate (${(RELAY_BYTES_PER_SECOND / 2 ** 20).toFixed(0)} MiB/s; app/shared/schema/limits.ts), whatever the link; this run crossed it at ${relayed.megabytesPerSecond.toFixed(1)} MB/s.`,
  ],
};
writeBenchJson('transfer', result);
const t = table(
  [
    'path',
    'MB',
    'all verified (s)',
    'first image (s)',
    'MB/s',
    'verified',
    'session p50 / p95 during (ms)',
    'after (ms)',
  ],
  rows.map((r) => [
    r.path,
    r.bytes / 1e6,
    r.seconds,
    r.firstImageSeconds,
    r.megabytesPerSecond,
    r.verified ? 'yes' : 'NO',
    `${r.sessionLatencyDuringMs.p50.toFixed(1)} / ${r.sessionLatencyDuringMs.p95.toFixed(1)} (n ${r.sessionLatencyDuringMs.n})`,
    `${r.sessionLatencyAfterMs.p50.toFixed(1)} / ${r.sessionLatencyAfterMs.p95.toFixed(1)}`,
  ]),
);
const md = [
  '# Study transfer between peers',
  '',
  `Measured by \`npm run bench:transfer\` on ${env.machine}, ${env.browser}, renderer ${env.renderer}, separate browser processes on loopback; the demo study as shipped (${(identity.bytes / 1e6).toFixed(1)} MB, ${identity.id.slice(0, 12)}…).`,
  '',
  t,
  '',
  ...result.notes.map((n) => `- ${n}`),
  '',
].join('\n');
publishReport('transfer', md, [
  '',
  `Measured by \`npm run bench:transfer\` on ${env.machine}, ${env.browser}, separate browser processes on loopback; the demo study as shipped (${(identity.bytes / 1e6).toFixed(1)} MB). "Session" is the latency of a device edit (one every 50 ms) from the serving peer to the fetching one while the study streams, and after.`,
  '',
  t,
  '',
  ...result.notes.map((n) => `- ${n}`),
  '',
]);
