/**
 * A retrieve that resumes (preprocess/import/dicomwebResume.ts, issue 32), against a real
 * Orthanc: an empty store gets the whole series in one WADO-RS answer, byte for byte as the
 * files were written; a store holding some instances asks for the rest only, one instance
 * request each after a QIDO list; a connection cut mid-body and a Cancel keep the instances
 * that arrived whole, and the next call completes the series with the same bytes. The command
 * line's import keeps them on disk between its runs: the same import again asks for the rest
 * only, and gives the package the files give.
 */
import { existsSync, mkdirSync, readdirSync, readFileSync, statSync } from 'node:fs';
import { join } from 'node:path';
import { afterAll, beforeAll, beforeEach, describe, expect, it } from 'vitest';
import { DicomWebError, type DicomWebServer } from '../../preprocess/import/dicomweb.ts';
import {
  listInstances,
  memoryInstanceStore,
  retrieveMissing,
} from '../../preprocess/import/dicomwebResume.ts';
import { importFromDicomWeb } from '../../preprocess/import/nodeDicomweb.ts';
import { runImport } from '../../preprocess/import/nodeImport.ts';
import { instanceFolder } from '../../preprocess/import/nodeInstanceStore.ts';
import { writeDicomSlice } from '../support/dicomWriter.ts';
import { expectSamePackage, tempDir } from '../support/importFixtures.ts';
import { orthancMissing, startOrthanc, type OrthancProcess } from '../support/orthanc.ts';

const STUDY = '1.2.826.0.1.3680043.9.7777.1';
const SERIES = '1.2.826.0.1.3680043.9.7777.1.5';
const COUNT = 12;

const missing = orthancMissing();
const { dir, remove } = tempDir();
let pacs: OrthancProcess | null = null;
/** The written files' bytes by SOPInstanceUID (writeDicomSlice's `…7777.<series>.<instance>`). */
const written = new Map<string, Buffer>();

beforeAll(async () => {
  if (missing) return;
  pacs = await startOrthanc();
  const folder = join(dir, 'cine');
  mkdirSync(folder, { recursive: true });
  for (let n = 1; n <= COUNT; n++)
    writeDicomSlice(join(folder, `IM-${n}.dcm`), {
      // Big enough that a cut after a third of the body falls between instances' ends.
      rows: 96,
      columns: 96,
      position: [0, 0, 6 * Math.floor((n - 1) / 4)],
      triggerTimeMs: ((n - 1) % 4) * 200,
      heartRateBpm: 60,
      instance: n,
      seriesUid: SERIES,
      seriesNumber: 5,
      pixels: Uint16Array.from({ length: 96 * 96 }, (_, i) => (i * 3 + n * 17) % 900),
    });
  for (const f of readdirSync(folder)) {
    const n = Number(/IM-(\d+)/.exec(f)![1]);
    written.set(`1.2.826.0.1.3680043.9.7777.5.${n}`, readFileSync(join(folder, f)));
  }
  expect(await pacs.seed([...readdirSync(folder)].map((f) => join(folder, f)))).toBe(COUNT);
}, 60_000);
afterAll(async () => {
  await pacs?.stop();
  remove();
});
beforeEach((ctx) => ctx.skip(!!missing, missing ?? ''));

/** The server through a fetch that records each request's path (after the base URL). */
function recorded(o: { cutAfterBytes?: number; signal?: AbortSignal } = {}) {
  const paths: string[] = [];
  const server: DicomWebServer = {
    url: pacs!.dicomWeb,
    ...(o.signal ? { signal: o.signal } : {}),
    fetch: async (input, init) => {
      const url = String(input);
      paths.push(url.slice(pacs!.dicomWeb.length).split('?')[0]!);
      const r = await fetch(input, init);
      if (o.cutAfterBytes === undefined || !r.body) return r;
      // The connection breaks after `cutAfterBytes` of the body.
      let sent = 0;
      const reader = r.body.getReader();
      const cut = new ReadableStream<Uint8Array>({
        async pull(c) {
          const x = await reader.read();
          if (x.done) return c.close();
          if (sent + x.value.length > o.cutAfterBytes!) {
            c.enqueue(x.value.subarray(0, o.cutAfterBytes! - sent));
            await reader.cancel();
            return c.error(new TypeError('terminated', { cause: { code: 'ECONNRESET' } }));
          }
          sent += x.value.length;
          c.enqueue(x.value);
        },
      });
      return new Response(cut, { status: r.status, headers: r.headers });
    },
  };
  return { server, paths };
}

async function expectWritten(store: ReturnType<typeof memoryInstanceStore>) {
  expect([...store.instances.keys()].sort()).toEqual([...written.keys()].sort());
  for (const [sop, b] of store.instances)
    expect(Buffer.from(await b.arrayBuffer()).equals(written.get(sop)!), sop).toBe(true);
}

describe('a resumable retrieve from a real Orthanc', () => {
  it('lists the instances; an empty store gets the whole series in one request', async () => {
    const { server, paths } = recorded();
    expect((await listInstances(server, STUDY, SERIES)).sort()).toEqual([...written.keys()].sort());
    const store = memoryInstanceStore();
    const seen: number[] = [];
    const r = await retrieveMissing(server, STUDY, SERIES, store, {
      expected: COUNT,
      onProgress: (p) => seen.push(p.held),
    });
    expect(r).toEqual({ fetched: COUNT, resumed: false, instances: null });
    expect(paths.slice(1)).toEqual([`/studies/${STUDY}/series/${SERIES}`]);
    expect(Math.max(...seen)).toBe(COUNT);
    await expectWritten(store);
  });

  it('a store holding some asks only for the rest, an instance at a time', async () => {
    const store = memoryInstanceStore();
    const sops = [...written.keys()];
    for (const sop of sops.slice(0, 5))
      store.put(sop, new Blob([new Uint8Array(written.get(sop)!)]));
    const { server, paths } = recorded();
    const r = await retrieveMissing(server, STUDY, SERIES, store);
    expect(r).toEqual({ fetched: COUNT - 5, resumed: true, instances: expect.any(Array) });
    expect(r.instances!.sort()).toEqual([...written.keys()].sort());
    expect(paths[0]).toBe(`/studies/${STUDY}/series/${SERIES}/instances`);
    expect(paths.slice(1).sort()).toEqual(
      sops
        .slice(5)
        .map((s) => `/studies/${STUDY}/series/${SERIES}/instances/${s}`)
        .sort(),
    );
    await expectWritten(store);
  });

  it('a connection cut mid-body keeps the whole instances; the next call completes it', async () => {
    const store = memoryInstanceStore();
    const total = [...written.values()].reduce((a, b) => a + b.length, 0);
    const cut = recorded({ cutAfterBytes: Math.round(total / 3) });
    const e = await retrieveMissing(cut.server, STUDY, SERIES, store).catch((x: unknown) => x);
    expect(e).toBeInstanceOf(DicomWebError);
    expect((e as Error).message).toMatch(
      new RegExp(`^${pacs!.dicomWeb}: series ${SERIES}: the connection broke after \\d+ bytes`),
    );
    expect(store.size).toBeGreaterThan(0);
    expect(store.size).toBeLessThan(COUNT);
    const held = store.size;
    const again = recorded();
    expect(await retrieveMissing(again.server, STUDY, SERIES, store)).toEqual({
      fetched: COUNT - held,
      resumed: true,
      instances: expect.any(Array),
    });
    expect(again.paths.length).toBe(1 + COUNT - held);
    await expectWritten(store);
  });

  it('Cancel (an aborted signal) keeps what arrived; the next call completes it', async () => {
    const store = memoryInstanceStore();
    const abort = new AbortController();
    const { server } = recorded({ signal: abort.signal });
    const e = await retrieveMissing(server, STUDY, SERIES, store, {
      // Cancel once the third instance is whole.
      onProgress: (p) => p.held >= 3 && abort.abort(),
    }).catch((x: unknown) => x);
    expect(e).toBeInstanceOf(DicomWebError);
    expect((e as Error).message).toMatch(/cancelled/);
    expect(store.size).toBeGreaterThanOrEqual(3);
    await retrieveMissing(recorded().server, STUDY, SERIES, store);
    await expectWritten(store);
  });
});

describe("the command line's import resumes (nodeInstanceStore.ts)", () => {
  it('a cut keeps the whole instances on disk; the same import asks only for the rest, and gives the package the files give', async () => {
    const keepIn = join(dir, 'kept');
    const out = join(dir, 'from-pacs');
    const total = [...written.values()].reduce((a, b) => a + b.length, 0);
    const cut = recorded({ cutAfterBytes: Math.round(total / 2) });
    const e = await importFromDicomWeb({
      server: cut.server,
      study: STUDY,
      out,
      label: 'resume',
      keepIn,
    }).catch((x: unknown) => x);
    expect(e).toBeInstanceOf(DicomWebError);
    const m = new RegExp(
      `^${pacs!.dicomWeb}: series ${SERIES}: the connection broke after \\d+ bytes.*; the (\\d+) instance\\(s\\) that arrived whole are kept in (\\S+) \\(readable by you only\\): run the same command again to retrieve only the rest$`,
    ).exec((e as Error).message);
    expect(m, (e as Error).message).not.toBeNull();
    const folder = instanceFolder(pacs!.dicomWeb, STUDY, SERIES, keepIn);
    expect(m![2]).toBe(folder);
    expect(existsSync(out)).toBe(false);
    // Whole instances only, byte for byte as written, named by their SOP; the owner's alone.
    const held = readdirSync(folder);
    expect(held.length).toBe(Number(m![1]));
    expect(held.length).toBeGreaterThan(0);
    expect(held.length).toBeLessThan(COUNT);
    for (const f of held)
      expect(readFileSync(join(folder, f)).equals(written.get(f.replace(/\.dcm$/, ''))!), f).toBe(
        true,
      );
    expect(statSync(folder).mode & 0o077).toBe(0);

    const again = recorded();
    const r = await importFromDicomWeb({
      server: again.server,
      study: STUDY,
      out,
      label: 'resume',
      keepIn,
    });
    expect(r.retrieved[0]!.resumedFrom).toBe(held.length);
    // The series search, the instance list, then one request per instance not held.
    expect(again.paths.filter((p) => p.includes('/instances/'))).toHaveLength(COUNT - held.length);
    expect(again.paths.filter((p) => p === `/studies/${STUDY}/series/${SERIES}`)).toEqual([]);
    expect(existsSync(folder)).toBe(false);
    const fromFiles = join(dir, 'from-files');
    await runImport({ mr: [join(dir, 'cine')], out: fromFiles, label: 'resume' });
    expectSamePackage(fromFiles, out);
  });
});
