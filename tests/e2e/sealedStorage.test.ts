/**
 * The browser build at rest (issue 33): what the page keeps in IndexedDB holds no comment text
 * or author in clear. Real Chromium, real IndexedDB, real WebCrypto; every value of every
 * database of the origin read raw through the page's own indexedDB API and searched for the
 * canaries (strings, and bytes as UTF-8 or UTF-16). The sealed log is the app's own
 * (app/renderer/collab/sealedIdb.ts); its key a non-extractable CryptoKey kept beside it.
 *
 * Asserted: an earlier version's plain y-indexeddb log — the scan sees its canary — is sealed
 * once on load and deleted, its comment still shown; a comment made in the page is stored
 * sealed (the log grows, no canary anywhere) and a reload shows it again.
 */
import type { ProbeWindow } from '../../app/renderer/probe/probeTypes.ts';
import { afterAll, beforeAll, describe, expect, it } from 'vitest';
import type { Browser, Page } from 'playwright-core';
import * as Y from 'yjs';
import { addComment } from '../../app/shared/scene/sceneDoc.ts';
import { waitForApp, type PageLog } from '../support/browser.ts';
import { plainComment } from '../support/comments.ts';
import { openApp } from '../support/e2e.ts';

const OLD_TEXT = 'canary-old-4c1d9e kept from before sealing';
const OLD_AUTHOR = 'Dr Oldcanary-77a0';
const TEXT = 'canary-new-b83f02 rim deficient';
const AUTHOR = 'Dr Newcanary-e5c4';
const CANARIES = [OLD_TEXT, OLD_AUTHOR, TEXT, AUTHOR];

let browser: Browser, page: Page, log: PageLog;
beforeAll(async () => {
  ({ browser, page, log } = await openApp({
    viewport: { width: 760, height: 520 },
    study: 'small',
  }));
});
afterAll(async () => {
  await browser?.close();
});

const persistence = () =>
  page.evaluate(() => (window as unknown as ProbeWindow).__atrium.persistence());
const comments = () =>
  page.evaluate(() =>
    Object.values((window as unknown as ProbeWindow).__atrium.collab().scene.comments).map((c) => [
      c.author,
      c.text,
    ]),
  );
const databases = () =>
  page.evaluate(async () => (await indexedDB.databases()).map((d) => d.name ?? '').sort());

/** `<database>/<store>` for every store of the origin's IndexedDB holding a canary in clear. */
const inClear = (needles: readonly string[]) =>
  page.evaluate(async (needles) => {
    const hits = new Set<string>();
    const bytesHold = (b: Uint8Array) =>
      [0, 1].some((at) => {
        const u8 = new TextDecoder('utf-8').decode(b.subarray(at));
        const u16 = new TextDecoder('utf-16le').decode(b.subarray(at));
        return needles.some((n) => u8.includes(n) || u16.includes(n));
      });
    const holds = (v: unknown, depth: number): boolean => {
      if (typeof v === 'string') return needles.some((n) => v.includes(n));
      if (v instanceof ArrayBuffer) return bytesHold(new Uint8Array(v));
      if (ArrayBuffer.isView(v))
        return bytesHold(new Uint8Array(v.buffer, v.byteOffset, v.byteLength));
      if (!v || typeof v !== 'object' || v instanceof CryptoKey || depth > 8) return false;
      return Object.values(v).some((x) => holds(x, depth + 1));
    };
    const all = <T>(r: IDBRequest<T>) =>
      new Promise<T>((ok, fail) => {
        r.onsuccess = () => ok(r.result);
        r.onerror = () => fail(r.error);
      });
    for (const { name } of await indexedDB.databases()) {
      if (!name) continue;
      const db = await all(indexedDB.open(name));
      for (const store of [...db.objectStoreNames]) {
        const s = db.transaction(store).objectStore(store);
        const [keys, values] = await Promise.all([all(s.getAllKeys()), all(s.getAll())]);
        if ([...keys, ...values].some((v) => holds(v, 0))) hits.add(`${name}/${store}`);
      }
      db.close();
    }
    return [...hits].sort();
  }, needles);

/** Rows of the room's sealed log. */
const sealedRows = (key: string) =>
  page.evaluate(
    (name) =>
      new Promise<number>((ok, fail) => {
        const req = indexedDB.open(name);
        req.onerror = () => fail(req.error);
        req.onsuccess = () => {
          const c = req.result.transaction('updates').objectStore('updates').count();
          c.onsuccess = () => {
            req.result.close();
            ok(c.result);
          };
        };
      }),
    `atrium-sealed-${key}`,
  );

describe('the browser build at rest', () => {
  it("an earlier version's plain y-indexeddb log is sealed once, then deleted; its comment is kept", async () => {
    const [p] = await persistence();
    expect(p).toMatchObject({ kind: 'indexeddb', errors: [] });
    const key = p!.key;
    // The log as y-indexeddb wrote it: the document's updates in clear, a `custom` store beside.
    const doc = new Y.Doc();
    addComment(doc, plainComment(OLD_AUTHOR, OLD_TEXT, { time: Date.now() }), 'earlier');
    const update = [...Y.encodeStateAsUpdate(doc)];
    await page.evaluate(
      ([name, bytes]) =>
        new Promise<void>((ok, fail) => {
          const req = indexedDB.open(name as string);
          req.onupgradeneeded = () => {
            req.result.createObjectStore('updates', { autoIncrement: true });
            req.result.createObjectStore('custom');
          };
          req.onerror = () => fail(req.error);
          req.onsuccess = () => {
            const tx = req.result.transaction('updates', 'readwrite');
            tx.objectStore('updates').add(new Uint8Array(bytes as number[]));
            tx.oncomplete = () => {
              req.result.close();
              ok();
            };
            tx.onerror = () => fail(tx.error);
          };
        }),
      [`atrium-${key}`, update] as const,
    );
    // The scan sees a canary in clear where there is one.
    expect(await inClear(CANARIES)).toEqual([`atrium-${key}/updates`]);

    await page.reload();
    expect((await waitForApp(page)).ready).toBe(true);
    await page.waitForFunction(
      (t) =>
        Object.values((window as unknown as ProbeWindow).__atrium.collab().scene.comments).some(
          (c) => c.text === t,
        ),
      OLD_TEXT,
    );
    expect(await comments()).toContainEqual([OLD_AUTHOR, OLD_TEXT]);
    const names = await databases();
    expect(names).toContain(`atrium-sealed-${key}`);
    expect(names).not.toContain(`atrium-${key}`);
    expect(await inClear(CANARIES)).toEqual([]);
    expect((await persistence())[0]!.errors).toEqual([]);
  });

  it('a comment made in the page is kept sealed, no text or author in clear, and a reload shows it', async () => {
    const key = (await persistence())[0]!.key;
    const before = await sealedRows(key);
    await page.getByLabel('Your name').fill(AUTHOR);
    await page.getByLabel('Your name').press('Enter');
    await page.getByLabel('Comment', { exact: true }).fill(TEXT);
    await page.getByRole('button', { name: 'Add comment' }).click();
    await page.waitForFunction(
      ([name, n]) =>
        new Promise<boolean>((ok) => {
          const req = indexedDB.open(name as string);
          req.onerror = () => ok(false);
          req.onsuccess = () => {
            const c = req.result.transaction('updates').objectStore('updates').count();
            c.onsuccess = () => {
              req.result.close();
              ok(c.result > (n as number));
            };
          };
        }),
      [`atrium-sealed-${key}`, before] as const,
    );
    expect(await comments()).toContainEqual([AUTHOR, TEXT]);
    expect(await inClear(CANARIES)).toEqual([]);

    await page.reload();
    expect((await waitForApp(page)).ready).toBe(true);
    await page.waitForFunction(
      (t) =>
        Object.values((window as unknown as ProbeWindow).__atrium.collab().scene.comments).some(
          (c) => c.text === t,
        ),
      TEXT,
    );
    expect(await comments()).toEqual(
      expect.arrayContaining([
        [AUTHOR, TEXT],
        [OLD_AUTHOR, OLD_TEXT],
      ]),
    );
    await page.locator('.comment-text bdi', { hasText: TEXT }).waitFor();
    expect(await inClear(CANARIES)).toEqual([]);
    expect((await persistence())[0]!.errors).toEqual([]);
    expect(log.errors).toEqual([]);
  });
});
