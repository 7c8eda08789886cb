/**
 * npm run bench:trust — what the trust layer holds and what it costs, against the real
 * signaling process (its blind relay) on loopback, with real y-websocket members over the
 * page's own sealing socket (Node's WebCrypto and `ws`):
 *
 * - every attack tried, with whether it held (`attacks: [{name, held, detail}]`);
 * - the relay's peak RSS while the floods run (`relayPeakRssMb`, target ≤ 300);
 * - change → arrival p50 sealed and signed over the same path with a null codec (framing only,
 *   no crypto), interleaved in one run (`sealedOverPlainP50`, target ≤ 1.15), and bytes added;
 * - one comment's append to the SQLite store at 10,000 comments (`appendMsAt10k`, target ≤ 10).
 *
 * The harness (trustHarness.ts), the cost of sealing (sealingCost.ts) and the store figure
 * (commentAppend.ts) are modules of their own. Writes docs/bench/trust.json and .md and the
 * README block.
 */
import { once } from 'node:events';
import { mkdir, mkdtemp, rm, symlink, writeFile } from 'node:fs/promises';
import { connect, type Socket } from 'node:net';
import { execFileSync } from 'node:child_process';
import { tmpdir } from 'node:os';
import { join } from 'node:path';
import WebSocket from 'ws';
import * as Y from 'yjs';
import { WebsocketProvider } from 'y-websocket';
import { inviteKeys, newInvite, viewerInvite } from '../../app/shared/scene/invite.ts';
import { addComment } from '../../app/shared/scene/sceneDoc.ts';
import { MAX_COMMENTS } from '../../app/shared/schema/fields.ts';
import {
  commentIdFor,
  newIdentity,
  signComment,
  verifyComment,
} from '../../app/shared/trust/authorship.ts';
import { createFrameCodec, FRAME_VERSION } from '../../app/shared/trust/frames.ts';
import { RELAY_PROTOCOLS } from '../../app/shared/trust/relayControl.ts';
import { dirSource } from '../../preprocess/studyFs.ts';
import { readdirSync } from 'node:fs';
import { openDesktopStore } from '../../app/main/desktopStore.ts';
import { filesHolding } from '../support/atRest.ts';
import { testKeychain } from '../support/testKeychain.ts';
import { commentAppendCost } from './commentAppend.ts';
import { sealingCost } from './sealingCost.ts';
import { startTrustHarness, update } from './trustHarness.ts';
import { environment, publishReport, table, targetsLine, writeBenchJson } from './benchSupport.ts';
import { plainComment } from '../support/comments.ts';

const h = await startTrustHarness();
const { server, health, until, pair, raw, closed, honestStillWorks, attacks, attack, hold } = h;

// ---- attacks ----
const invite = await newInvite(server.url);
const keys = await inviteKeys(invite);
const [a, b] = await pair(invite);

await attack('eavesdrop on the relay (even in the derived room)', async () => {
  const spy = await raw(keys.relayRoom);
  addComment(a.doc, plainComment('Dr Confidential', 'Aortic rim 2 mm'), 'a');
  await until(() => b.doc.getMap('comments').size === 1);
  const heard = Buffer.concat(spy.seen);
  spy.ws.close();
  hold(spy.seen.length > 0, 'heard nothing at all (the test did not run)');
  hold(!heard.includes('Confidential') && !heard.includes('Aortic'), 'plaintext on the relay');
  return `${spy.seen.length} frames, ${heard.length} bytes heard: no plaintext`;
});
await attack('join the relay with only the room id', async () => {
  const byId = await raw(invite.room);
  await honestStillWorks(a, b, 61);
  byId.ws.close();
  hold(
    byId.seen.every((f) => f[0] === 0),
    'a session frame reached the room-id room',
  );
  return 'reached an empty room: the relay room is named from the read key';
});
await attack('inject as a plain y-websocket client (knowing the relay room)', async () => {
  const d = new Y.Doc();
  const p = new WebsocketProvider(`${server.url}/relay`, keys.relayRoom, d, {
    WebSocketPolyfill: WebSocket as unknown as typeof globalThis.WebSocket,
    disableBc: true,
  });
  const ev = await new Promise<{ code: number }>((ok) =>
    p.once('connection-close', (e) => ok(e as unknown as { code: number })),
  );
  p.destroy();
  hold(ev.code === 1008, `closed with ${ev.code}`);
  return 'closed 1008 (not a sealed frame); nothing forwarded';
});
await attack('inject sealed under another key', async () => {
  const before = a.refused.length;
  const r = await raw(keys.relayRoom);
  const stranger = createFrameCodec(await inviteKeys(await newInvite(server.url)));
  r.ws.send((await stranger.seal(update(38)))!);
  await until(() => a.refused.length > before);
  r.ws.close();
  hold(a.doc.getMap('occluder').get('waistMm') !== 38, 'applied');
  return `refused: ${a.refused.at(-1)}`;
});
await attack('viewer writes (sealed right, signed by its own key)', async () => {
  const before = a.refused.length;
  const r = await raw(keys.relayRoom);
  const vk = await inviteKeys(viewerInvite(invite));
  const other = await inviteKeys(await newInvite(server.url));
  const forger = createFrameCodec({ ...vk, sign: other.sign, canWrite: true });
  r.ws.send((await forger.seal(update(38)))!);
  const viewerCodec = createFrameCodec(vk);
  const own = await viewerCodec.seal(update(38));
  await until(() => a.refused.length > before);
  r.ws.close();
  hold(own === null, 'a viewer codec sealed an update');
  hold(a.doc.getMap('occluder').get('waistMm') !== 38, 'applied');
  return `refused: ${a.refused.at(-1)}; a viewer's own codec will not seal an update`;
});
await attack(
  'viewer writes on this build’s relay protocol (bare, or signed for the relay by its own key)',
  async () => {
    const before = [a.refused.length, b.refused.length];
    const unchecked = (await health()).relay.uncheckedUpdates;
    const vk = await inviteKeys(viewerInvite(invite));
    const other = await inviteKeys(await newInvite(server.url));
    const forger = createFrameCodec({ ...vk, sign: other.sign, canWrite: true });
    const f = (await forger.seal(update(38)))!;
    const signed = (await forger.sealForRelay(update(38)))!;
    const why: string[] = [];
    for (const bytes of [f, signed]) {
      const r = await raw(keys.relayRoom, { protocol: RELAY_PROTOCOLS[2] });
      const gone = once(r.ws, 'close') as Promise<[number, Buffer]>;
      r.ws.send(bytes);
      const [code, reason] = await gone;
      why.push(`${code} ${reason.toString()}`);
    }
    await honestStillWorks(a, b, 60);
    hold(
      why.every((w) => w.startsWith('1008 ')),
      why.join('; '),
    );
    hold(
      a.refused.length === before[0] && b.refused.length === before[1],
      'a forged frame reached a member',
    );
    hold((await health()).relay.uncheckedUpdates === unchecked, 'passed on unchecked');
    return `closed by the relay before any member saw it: ${why.join('; ')}`;
  },
);
await attack('forged authorship (edit, re-sign, move a colleague’s comment)', async () => {
  const me = await newIdentity();
  const evil = await newIdentity();
  const id = await commentIdFor(me.publicKey);
  const base = plainComment('Dr Able', 'rim 4 mm');
  const c = await signComment(me, id, base);
  const results = [
    await verifyComment(id, { ...c, text: 'rim 9 mm' }),
    await verifyComment(id, await signComment(evil, id, { ...base, text: 'rim 9 mm' })),
    await verifyComment(await commentIdFor(me.publicKey), c),
  ];
  hold(
    results.every((r) => r === 'forged'),
    results.join(','),
  );
  return 'all three read as forged; the e2e suite shows the signed version kept and put back';
});

/** Junk of `bytes` bytes behind a valid version byte: it passes the relay's first check. */
const junkFrame = (bytes: number, fill: number) => {
  const f = Buffer.alloc(bytes, fill);
  f[0] = FRAME_VERSION;
  return f;
};
/**
 * Send `frame` until the relay closes the socket or `max` are sent, never more than `queued`
 * bytes waiting on this side; how many were sent.
 */
async function flood(ws: WebSocket, frame: Buffer, max = Infinity, queued = 4 << 20) {
  let sent = 0;
  while (ws.readyState === WebSocket.OPEN && sent < max) {
    ws.send(frame);
    sent++;
    while (ws.bufferedAmount > queued && ws.readyState === WebSocket.OPEN)
      await new Promise((ok) => setTimeout(ok, 1));
  }
  return sent;
}

const dropsBefore = (await health()).relay.slowReaders;
await attack('big-frame flood (the old relay parsed every sync request)', async () => {
  const r = await raw(keys.relayRoom);
  const sent = await flood(r.ws, junkFrame(1024 * 1024, 7), 300);
  await closed(r.ws);
  await honestStillWorks(a, b, 62);
  return `flooder cut off after ${sent} MiB (byte budget); honest pair unaffected`;
});
await attack('awareness-sized flood: 400 × 256 KiB', async () => {
  const r = await raw(keys.relayRoom);
  const sent = await flood(r.ws, junkFrame(256 * 1024, 3), 400);
  await closed(r.ws);
  await honestStillWorks(a, b, 63);
  hold(sent < 400, 'all 400 accepted');
  return `cut off after ${sent} frames`;
});
await attack('slow reader (never reads) while others send', async () => {
  const slow = await raw(keys.relayRoom);
  (slow.ws as unknown as { _socket: Socket })._socket.pause();
  const senders = await Promise.all([0, 1, 2, 3].map(() => raw(keys.relayRoom)));
  const frame = junkFrame(256 * 1024, 5);
  await Promise.all(senders.map((s) => flood(s.ws, frame, Infinity, 1 << 20)));
  let dropped = 0;
  const t0 = Date.now();
  while (!dropped && Date.now() - t0 < 10_000)
    dropped = (await health()).relay.slowReaders - dropsBefore;
  slow.ws.terminate();
  hold(dropped > 0, 'the slow reader was kept');
  await honestStillWorks(a, b, 64);
  return `the paused reader dropped at its queue ceiling (${dropped} receivers dropped in all: readers in this busy flooding process too, which reconnect)`;
});
await attack('room squatting: 500 sockets in 500 rooms from one address', async () => {
  let refused = 0;
  const socks: WebSocket[] = [];
  await Promise.all(
    Array.from({ length: 500 }, (_, i) => {
      const ws = new WebSocket(`${server.url}/relay/squat${i}aaaaaaaaaaaaaaaaaa`, {
        localAddress: '127.0.0.3',
      });
      socks.push(ws);
      return new Promise<void>((ok) => {
        ws.on('open', () => ok());
        ws.on('error', () => ok());
        ws.on('unexpected-response', (_q, res) => {
          if (res.statusCode === 503) refused++;
          ok();
        });
      });
    }),
  );
  const [c, d] = await pair(await newInvite(server.url));
  await honestStillWorks(c, d, 65);
  for (const s of socks) s.terminate();
  hold(refused > 0, 'every squatting socket accepted');
  return `${refused} of 500 refused (per-address cap); a new room opened for honest members`;
});
await attack('slowloris: 300 half-open requests', async () => {
  const t0 = Date.now();
  const socks: Socket[] = [];
  for (let i = 0; i < 300; i++) {
    const s = connect({ host: '127.0.0.1', port: server.port, localAddress: '127.0.0.4' });
    s.on('error', () => undefined);
    s.write('GET /relay/x HTTP/1.1\r\nHost: 127.0.0.1\r\n');
    socks.push(s);
  }
  await honestStillWorks(a, b, 66);
  // Closed by the header timeout, or refused at once past the per-address socket cap.
  await Promise.all(
    socks.map((s) => (s.destroyed ? null : new Promise((ok) => s.once('close', ok)))),
  );
  return `honest pair unaffected; all closed by the header timeout after ${((Date.now() - t0) / 1000).toFixed(1)} s`;
});
await attack('symbolic link and FIFO in a study package', async () => {
  const root = await mkdtemp(join(tmpdir(), 'atrium-trust-'));
  try {
    const dir = join(root, 'pkg');
    await mkdir(dir);
    await writeFile(join(root, 'secret'), 'x');
    await symlink(join(root, 'secret'), join(dir, 'manifest.json'));
    execFileSync('mkfifo', [join(dir, 'chunk.bin')]);
    const src = dirSource(dir);
    const why = await Promise.all(
      ['manifest.json', 'chunk.bin'].map((f) =>
        src.read(f, 1000).then(
          () => 'read',
          (e: Error) => e.message.split(': ').at(-1)!,
        ),
      ),
    );
    hold(!why.includes('read'), why.join(', '));
    return why.join('; ');
  } finally {
    await rm(root, { recursive: true, force: true });
  }
});
await attack('read the comments at rest (the desktop store’s files, and a canary)', async () => {
  const root = await mkdtemp(join(tmpdir(), 'atrium-at-rest-'));
  try {
    const canaries = ['canary-at-rest-51c0 septal rim', 'Dr Canary-at-rest'];
    const opened = openDesktopStore(root, testKeychain());
    const doc = new Y.Doc();
    doc.on('update', (u: Uint8Array) => opened.store.append('room-at-rest', u));
    for (let i = 0; i < 5; i++)
      addComment(doc, plainComment(canaries[1]!, `${canaries[0]} #${i}`), 'me');
    const open = filesHolding(root, canaries);
    const found = opened.store.search('room-at-rest', 'canary-at-rest').length;
    opened.store.close();
    const closed = filesHolding(root, canaries);
    hold(found === 5, `the store lost comments (${found} of 5 found by its own search)`);
    hold(
      open.length === 0 && closed.length === 0,
      `in clear in ${[...open, ...closed].join(', ')}`,
    );
    return `5 comments stored and found by the store's search; no file (${readdirSync(root).join(', ')}) holds their text or author, open or closed`;
  } finally {
    await rm(root, { recursive: true, force: true });
  }
});
h.stopSampling();
const relayPeakRssMb = h.peakRss() / 2 ** 20;

// ---- cost of sealing and signing: change → arrival, sealed vs a null codec, interleaved ----
const { lat, sealedP50, plainP50, sealedBytes, plainBytes } = await sealingCost(
  pair,
  server.url,
  keys,
);

// ---- comment append at 10,000 comments ----
const { appendMsAt0, appendMsAt10k, storedComments, capRefusesNew } = await commentAppendCost();

h.stop();

// ---- report ----
const env = environment('(none: Node members)', 'none');
const result = {
  environment: {
    ...env,
    browser: 'none (Node y-websocket members over the sealing socket, ws)',
    transport: 'blind relay (real signaling process), loopback',
  },
  attacks,
  relayPeakRssMb,
  sealedOverPlainP50: sealedP50 / plainP50,
  sealedP50Ms: sealedP50,
  plainP50Ms: plainP50,
  changes: lat.sealed.length,
  bytesAddedPerChange: sealedBytes - plainBytes,
  messageBytesPerChange: plainBytes,
  appendMsAt0,
  appendMsAt10k,
  storedComments,
  capRefusesNew,
};
writeBenchJson('trust', result);
const held = attacks.filter((x) => x.held).length;
// Each numeric target once: the rows' target column and the count of those not met read it.
const T = { rssMb: 300, sealedOverPlain: 1.15, appendMs: 10 };
const targets = [
  { what: 'attacks held', met: held === attacks.length },
  { what: 'relay peak RSS under the floods', met: relayPeakRssMb <= T.rssMb },
  { what: 'sealed + signed / null codec p50', met: result.sealedOverPlainP50 <= T.sealedOverPlain },
  { what: `comment append at ${storedComments} comments`, met: appendMsAt10k <= T.appendMs },
  { what: `comment ${MAX_COMMENTS + 1} refused`, met: capRefusesNew },
];
const unmetLine = targetsLine(targets);
const rows: (string | number)[][] = [
  ['attacks held', `${held} / ${attacks.length}`, 'all'],
  ['relay peak RSS under the floods (MB)', relayPeakRssMb, `≤ ${T.rssMb}`],
  [
    'change → arrival p50, sealed + signed / null codec',
    result.sealedOverPlainP50,
    `≤ ${T.sealedOverPlain}`,
  ],
  [
    'p50 sealed / null codec, added by sealing and signing (ms)',
    `${sealedP50.toFixed(2)} / ${plainP50.toFixed(2)}, ${(sealedP50 - plainP50).toFixed(2)}`,
    '–',
  ],
  ['bytes added per change (header, nonce, tag, signature)', result.bytesAddedPerChange, '–'],
  [
    `comment append at ${storedComments} comments (ms, median of 50)`,
    appendMsAt10k,
    `≤ ${T.appendMs}`,
  ],
  ['comment append in an empty room (ms)', appendMsAt0, '–'],
  [`comment ${MAX_COMMENTS + 1} refused, none evicted`, capRefusesNew ? 'yes' : '**no**', 'yes'],
];
const md = [
  '# bench:trust',
  '',
  `Machine: ${env.machine}; Node ${env.node}; ${result.environment.transport}; ${env.date}.`,
  '',
  table(['measure', 'result', 'target'], rows),
  '',
  unmetLine,
  '',
  '## Attacks',
  '',
  table(
    ['attack', 'held', 'detail'],
    attacks.map((x) => [x.name, x.held ? 'yes' : '**no**', x.detail.replace(/\|/g, '/')]),
  ),
  '',
  'The members are real y-websocket providers over the page’s sealing socket in Node (its',
  'WebCrypto); the browser-side attacks (eavesdropping and injecting through the signaling',
  'topic, a viewer link, forged comment edits and removals, a second room in one window) run in',
  'real Chromium processes in tests/e2e/collab.test.ts. The null codec frames messages as the',
  'relay requires but seals and signs nothing, in a room whose name carries no writer (where the',
  'relay checks nothing): the ratio is what sealing, the two signatures (the members’ and the',
  'relay’s, made at once), the relay’s check, verifying and opening add to one change on',
  `one path on loopback, where the whole path takes ${plainP50.toFixed(2)} ms with the null codec. A comment`,
  'append includes SQLite’s fsync',
  '(synchronous=FULL).',
  '',
].join('\n');
publishReport('trust', md, [
  `Measured by \`npm run bench:trust\` on ${env.machine}, Node ${env.node}, the real signaling process on loopback.`,
  '',
  table(['measure', 'result', 'target'], rows),
  '',
  unmetLine,
  '',
  'Every attack with its result: [docs/bench/trust.md](docs/bench/trust.md).',
]);
process.exit(0);
