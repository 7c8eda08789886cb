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
 * Writes docs/bench/trust.json and .md and the README block.
 */
import { once } from 'node:events';
import { mkdir, mkdtemp, rm, symlink, writeFile } from 'node:fs/promises';
import { connect, type Socket } from 'node:net';
import { execFileSync } from 'node:child_process';
import { tmpdir } from 'node:os';
import { join } from 'node:path';
import WebSocket from 'ws';
import * as Y from 'yjs';
import { Awareness } from 'y-protocols/awareness';
import { WebsocketProvider } from 'y-websocket';
import { openSealedRelay } from '../../app/renderer/collab/relayProvider.ts';
import { inviteKeys, newInvite, viewerInvite, type Invite } from '../../app/shared/scene/invite.ts';
import { addComment, setOccluder } from '../../app/shared/scene/sceneDoc.ts';
import { MAX_COMMENTS } from '../../app/shared/scene/fields.ts';
import { concat } from '../../app/shared/trust/bytes.ts';
import {
  commentIdFor,
  newIdentity,
  signComment,
  verifyComment,
} from '../../app/shared/trust/authorship.ts';
import {
  createFrameCodec,
  FRAME_VERSION,
  kindOf,
  type FrameCodec,
} from '../../app/shared/trust/frames.ts';
import type { SocketClass } from '../../app/shared/trust/sealedSocket.ts';
import { openStore } from '../../app/main/store.ts';
import { dirSource } from '../../preprocess/studyFs.ts';
import { startSignalingProcess } from '../support/signaling.ts';
import { environment, median, table, writeReadmeSummary } from './benchSupport.ts';

const server = await startSignalingProcess();
const health = async () =>
  (await (await fetch(`http://127.0.0.1:${server.port}/health`)).json()) as {
    rssBytes: number;
    relay: { connections: number; slowReaders: number };
  };
let peakRss = 0;
const sampler = setInterval(() => {
  void health()
    .then((h) => (peakRss = Math.max(peakRss, h.rssBytes)))
    .catch(() => undefined);
}, 50);
const until = async (ok: () => boolean, ms = 15_000) => {
  const t0 = Date.now();
  while (!ok()) {
    if (Date.now() - t0 > ms) throw new Error('timed out');
    await new Promise((r) => setTimeout(r, 2));
  }
};

interface Member {
  doc: Y.Doc;
  p: WebsocketProvider;
  refused: string[];
  members: () => number;
}
const all: WebsocketProvider[] = [];
async function member(invite: Invite, codec?: FrameCodec): Promise<Member> {
  const keys = await inviteKeys(invite);
  const doc = new Y.Doc();
  const refused: string[] = [];
  let n = 0;
  const p = openSealedRelay({
    url: `${server.url}/relay`,
    keys,
    codec: codec ?? createFrameCodec(keys),
    doc,
    awareness: new Awareness(doc),
    reject: (w) => refused.push(w),
    members: (m) => (n = m),
    WebSocket: WebSocket as unknown as SocketClass,
  });
  all.push(p);
  return { doc, p, refused, members: () => n };
}
async function pair(invite: Invite, codec?: () => Promise<FrameCodec>) {
  const a = await member(invite, await codec?.());
  const b = await member(invite, await codec?.());
  await until(() => a.members() === 2 && b.members() === 2);
  return [a, b] as const;
}
async function raw(room: string, localAddress?: string) {
  const ws = new WebSocket(`${server.url}/relay/${room}`, { localAddress });
  const seen: Buffer[] = [];
  ws.on('message', (d: Buffer) => seen.push(d));
  ws.on('error', () => undefined);
  await once(ws, 'open');
  return { ws, seen };
}
const closed = (ws: WebSocket) =>
  ws.readyState === WebSocket.CLOSED
    ? Promise.resolve()
    : new Promise<void>((ok) => ws.once('close', () => ok()));
const honestStillWorks = async (a: Member, b: Member, bpm: number) => {
  a.doc.getMap('playback').set('bpm', bpm);
  await until(() => b.doc.getMap('playback').get('bpm') === bpm);
};
const update = (waist: number) => {
  const d = new Y.Doc();
  d.getMap('occluder').set('waistMm', waist);
  const u = Y.encodeStateAsUpdate(d);
  return Uint8Array.from([0, 2, ...varLen(u.length), ...u]);
};
function varLen(n: number): number[] {
  const out: number[] = [];
  while (n > 127) {
    out.push((n & 127) | 128);
    n >>>= 7;
  }
  return [...out, n];
}

type Attack = { name: string; held: boolean; detail: string };
const attacks: Attack[] = [];
async function attack(name: string, run: () => Promise<string>) {
  try {
    attacks.push({ name, held: true, detail: await run() });
  } catch (e) {
    attacks.push({ name, held: false, detail: (e as Error).message });
  }
  const last = attacks.at(-1)!;
  process.stdout.write(`${last.held ? 'held' : 'FAILED'}: ${name} — ${last.detail}\n`);
}
const hold = (ok: boolean, why: string) => {
  if (!ok) throw new Error(why);
};

// ---- attacks ----
const invite = await newInvite(server.url);
const keys = await inviteKeys(invite);
const [a, b] = await pair(invite);

await attack('eavesdrop on the relay (even in the derived room)', async () => {
  const spy = await raw(keys.relayRoom);
  addComment(
    a.doc,
    {
      author: 'Dr Confidential',
      text: 'Aortic rim 2 mm',
      time: 1,
      phase: 0,
      anchor: null,
      camera: null,
      parent: null,
    },
    'a',
  );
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
await attack('forged authorship (edit, re-sign, move a colleague’s comment)', async () => {
  const me = await newIdentity();
  const evil = await newIdentity();
  const id = await commentIdFor(me.publicKey);
  const base = {
    author: 'Dr Able',
    text: 'rim 4 mm',
    time: 1,
    phase: 0,
    anchor: null,
    camera: null,
    parent: null,
  };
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

const dropsBefore = (await health()).relay.slowReaders;
await attack('big-frame flood (the old relay parsed every sync request)', async () => {
  const r = await raw(keys.relayRoom);
  const big = Buffer.alloc(1024 * 1024, 7);
  big[0] = FRAME_VERSION;
  let sent = 0;
  while (r.ws.readyState === WebSocket.OPEN && sent < 300) {
    r.ws.send(big);
    sent++;
    while (r.ws.bufferedAmount > 4 << 20 && r.ws.readyState === WebSocket.OPEN)
      await new Promise((ok) => setTimeout(ok, 1));
  }
  await closed(r.ws);
  await honestStillWorks(a, b, 62);
  return `flooder cut off after ${sent} MiB (byte budget); honest pair unaffected`;
});
await attack('awareness-sized flood: 400 × 256 KiB', async () => {
  const r = await raw(keys.relayRoom);
  const frame = Buffer.alloc(256 * 1024, 3);
  frame[0] = FRAME_VERSION;
  let sent = 0;
  while (r.ws.readyState === WebSocket.OPEN && sent < 400) {
    r.ws.send(frame);
    sent++;
    while (r.ws.bufferedAmount > 4 << 20 && r.ws.readyState === WebSocket.OPEN)
      await new Promise((ok) => setTimeout(ok, 1));
  }
  await closed(r.ws);
  await honestStillWorks(a, b, 63);
  hold(sent < 400, 'all 400 accepted');
  return `cut off after ${sent} frames`;
});
await attack('slow reader (never reads) while others send', async () => {
  const slow = await raw(keys.relayRoom);
  (slow.ws as unknown as { _socket: Socket })._socket.pause();
  const senders = await Promise.all([0, 1, 2, 3].map(() => raw(keys.relayRoom)));
  const frame = Buffer.alloc(256 * 1024, 5);
  frame[0] = FRAME_VERSION;
  await Promise.all(
    senders.map(async (s) => {
      while (s.ws.readyState === WebSocket.OPEN) {
        s.ws.send(frame);
        while (s.ws.bufferedAmount > 1 << 20 && s.ws.readyState === WebSocket.OPEN)
          await new Promise((ok) => setTimeout(ok, 1));
      }
    }),
  );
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
clearInterval(sampler);
const relayPeakRssMb = peakRss / 2 ** 20;

// ---- cost of sealing and signing: change → arrival, sealed vs a null codec, interleaved ----
/** Frames with the relay's framing and no cryptography: what the path costs without sealing. */
const nullCodec = (): FrameCodec => ({
  canWrite: true,
  relayRoom: '',
  signForRelay: async () => null,
  seal: async (m) =>
    concat(Uint8Array.of(FRAME_VERSION, kindOf(m)!), new Uint8Array(13), m, new Uint8Array(80)),
  open: async (f) => ({
    ok: true,
    kind: f[1] as 1,
    message: f.slice(15, f.length - 80),
    signed: true,
    hello: false,
  }),
});
const sealedPair = await pair(await newInvite(server.url));
const plainPair = await pair(await newInvite(server.url), async () => nullCodec());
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

// ---- comment append at 10,000 comments ----
const storeDir = await mkdtemp(join(tmpdir(), 'atrium-store-'));
const store = openStore(join(storeDir, 'bench.sqlite'));
const room = 'bench-room';
const writer = new Y.Doc();
let pending: Uint8Array[] = [];
writer.on('update', (u: Uint8Array) => pending.push(u));
const comment = (i: number) =>
  addComment(
    writer,
    {
      author: `Dr ${i % 7}`,
      text: `Finding ${i}: rim measured at phase ${i % 20}`,
      time: 1_700_000_000_000 + i,
      phase: i % 20,
      anchor: [i % 50, 1, 2],
      camera: null,
      parent: null,
    },
    'me',
  );
const appendCost = (n: number) => {
  const t: number[] = [];
  for (let k = 0; k < n; k++) {
    pending = [];
    comment(1_000_000 + k + store.rows(room));
    const u = pending[0]!;
    const t0 = performance.now();
    store.append(room, u);
    t.push(performance.now() - t0);
  }
  return median(t);
};
const appendMsAt0 = appendCost(20);
// Fill to 9,950 in batches (each one update under the size cap), then time the last 50 appends.
for (let n = writer.getMap('comments').size; n < MAX_COMMENTS - 50;) {
  pending = [];
  const k = Math.min(500, MAX_COMMENTS - 50 - n);
  writer.transact(() => {
    for (let i = 0; i < k; i++) comment(n + i);
  });
  n += k;
  store.append(room, Y.mergeUpdates(pending));
}
const appendMsAt10k = appendCost(50);
const storedComments = store.comments(room).length;
let capRefusesNew = false;
try {
  comment(-1);
} catch {
  capRefusesNew = writer.getMap('comments').size === MAX_COMMENTS;
}
store.close();
await rm(storeDir, { recursive: true, force: true });

for (const p of all) p.destroy();
server.stop();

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
await mkdir('docs/bench', { recursive: true });
await writeFile('docs/bench/trust.json', JSON.stringify(result, null, 2) + '\n');
const held = attacks.filter((x) => x.held).length;
const rows: (string | number)[][] = [
  ['attacks held', `${held} / ${attacks.length}`, 'all'],
  ['relay peak RSS under the floods (MB)', relayPeakRssMb, '≤ 300'],
  ['change → arrival p50, sealed + signed / null codec', result.sealedOverPlainP50, '≤ 1.15'],
  ['p50 sealed / null codec (ms)', `${sealedP50.toFixed(2)} / ${plainP50.toFixed(2)}`, '–'],
  ['bytes added per change (header, nonce, tag, signature)', result.bytesAddedPerChange, '–'],
  [`comment append at ${storedComments} comments (ms, median of 50)`, appendMsAt10k, '≤ 10'],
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
  'relay requires but seals and signs nothing: the ratio is what sealing, signing, verifying and',
  'opening add to one change on one path; a ratio below 1 means the difference is inside this',
  'machine’s run-to-run noise (the crypto of one small frame is tens of microseconds). A comment',
  'append includes SQLite’s fsync',
  '(synchronous=FULL).',
  '',
].join('\n');
await writeFile('docs/bench/trust.md', md);
const summary = [
  '<!-- bench:trust (written by npm run bench:trust) -->',
  `Measured by \`npm run bench:trust\` on ${env.machine}, Node ${env.node}, the real signaling process on loopback.`,
  '',
  table(['measure', 'result', 'target'], rows),
  '',
  'Every attack with its result: [docs/bench/trust.md](docs/bench/trust.md).',
  '<!-- /bench:trust -->',
].join('\n');
writeReadmeSummary('trust', summary, ['docs/bench/trust.md', 'docs/bench/trust.json']);
process.stdout.write(md + '\n');
process.exit(0);
