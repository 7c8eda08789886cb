/**
 * The browser host: the scene document persists in IndexedDB (sealed: sealedStorage.test.ts) —
 * a comment and an edit made offline survive a reload — and the page has no Node (`require`,
 * `process`) and carries its CSP. Real Chromium, real IndexedDB.
 */
import type { ProbeWindow } from '../../app/renderer/probe/probeTypes.ts';
import { mkdirSync, mkdtempSync, readFileSync, rmSync, writeFileSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { dirname, join } from 'node:path';
import { writePhantom } from '../../preprocess/writePhantom.ts';
import { centeredGrid } from '../../app/shared/phantom/phantom.ts';
import { afterAll, beforeAll, describe, expect, it } from 'vitest';
import type { Browser, Page } from 'playwright-core';
import { waitForApp, type PageLog } from '../support/browser.ts';
import { openApp } from '../support/e2e.ts';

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

const state = () =>
  page.evaluate(() => {
    const a = (window as unknown as ProbeWindow).__atrium;
    return { scene: a.collab().scene, persistence: a.persistence() };
  });
/** Entries the sealed log has written for the document (explicit signal that it is stored). */
const stored = (name: string) =>
  page.evaluate(
    (db) =>
      new Promise<number>((ok, fail) => {
        const req = indexedDB.open(db);
        req.onerror = () => fail(req.error);
        req.onsuccess = () => {
          const t = req.result.transaction('updates', 'readonly').objectStore('updates').count();
          t.onsuccess = () => {
            ok(t.result);
            req.result.close();
          };
        };
      }),
    `atrium-sealed-${name}`,
  );

describe('browser host', () => {
  it('has no Node in the page and carries its CSP', async () => {
    const r = await page.evaluate(() => ({
      require: typeof (window as unknown as { require?: unknown }).require,
      process: typeof (window as unknown as { process?: unknown }).process,
      csp:
        document
          .querySelector('meta[http-equiv="Content-Security-Policy"]')
          ?.getAttribute('content') ?? '',
      host: typeof (window as unknown as { atriumHost?: unknown }).atriumHost,
    }));
    expect(r).toMatchObject({ require: 'undefined', process: 'undefined', host: 'undefined' });
    expect(r.csp).toContain("default-src 'self'");
    expect(r.csp).toContain("script-src 'self'");
    expect(r.csp).toContain("object-src 'none'");
  });

  it('keeps the document in IndexedDB: a comment and an edit survive a reload', async () => {
    const { persistence } = await state();
    expect(persistence).toHaveLength(1);
    expect(persistence[0]!.kind).toBe('indexeddb');
    expect(persistence[0]!.key).toMatch(/^solo-[0-9a-f]+$/);
    const before = await stored(persistence[0]!.key);
    await page.getByLabel('Comment', { exact: true }).fill('Kept across a reload');
    await page.getByRole('button', { name: 'Add comment' }).click();
    // A peer's name and text are bidi-isolated in the list (a U+202E in them reorders nothing else).
    const isolated = await page.evaluate(() => {
      const text = [...document.querySelectorAll('.comment-text bdi')].find(
        (b) => b.textContent === 'Kept across a reload',
      );
      const author = text?.closest('li')?.querySelector('bdi.comment-author');
      return text && author
        ? [getComputedStyle(text).unicodeBidi, getComputedStyle(author).unicodeBidi]
        : null;
    });
    expect(isolated).toEqual(['isolate', 'isolate']);
    await page.getByLabel('Show LV myocardium').uncheck();
    await page.waitForFunction(
      ([db, n]) =>
        new Promise<boolean>((ok) => {
          const req = indexedDB.open(db as string);
          req.onsuccess = () => {
            const t = req.result.transaction('updates', 'readonly').objectStore('updates').count();
            t.onsuccess = () => {
              req.result.close();
              ok(t.result >= (n as number) + 2);
            };
          };
          req.onerror = () => ok(false);
        }),
      [`atrium-sealed-${persistence[0]!.key}`, before] as const,
    );
    await page.reload();
    expect((await waitForApp(page)).ready).toBe(true);
    await page.waitForFunction(() =>
      Object.values((window as unknown as ProbeWindow).__atrium.collab().scene.comments).some(
        (c) => c.text === 'Kept across a reload',
      ),
    );
    const after = await state();
    expect(after.scene.channels.myo.visible).toBe(false);
    expect(await page.getByLabel('Show LV myocardium').isChecked()).toBe(false);
    // And the comments export as CSV.
    const [download] = await Promise.all([
      page.waitForEvent('download'),
      page.getByRole('button', { name: 'Export comments (CSV)' }).click(),
    ]);
    // Saved by the browser and copied here (the shared Chromium is a connection: no local path).
    const saved = join(mkdtempSync(join(tmpdir(), 'atrium-csv-')), 'comments.csv');
    await download.saveAs(saved);
    const csv = readFileSync(saved, 'utf8');
    rmSync(dirname(saved), { recursive: true, force: true });
    expect(csv.split('\r\n')[0]).toBe('id,author,time,phase,parent,anchor,text');
    expect(csv).toContain('"Kept across a reload"');
    expect(log.errors).toEqual([]);
  });

  it('opens a study from a picked folder, keeps it across a reload, and refuses a bad folder', async () => {
    const tmp = mkdtempSync(join(tmpdir(), 'atrium-pick-'));
    try {
      const good = join(tmp, 'picked-study');
      await writePhantom(good, {
        mrPhases: 4,
        usPhases: 3,
        mrGrid: centeredGrid([24, 20, 16], [6, 6, 6], [5, 8, 10]),
        usGrid: centeredGrid([16, 16, 16], [8, 8, 8], [5, 8, 10]),
      });
      const bad = join(tmp, 'not-a-study');
      mkdirSync(bad);
      writeFileSync(join(bad, 'manifest.json'), '{"format": "atrium-study", "version": 1');
      const folder = page.getByLabel('Study folder');
      // A bad folder: a clear message, the open study stays (no navigation).
      await folder.setInputFiles(bad);
      await page.getByText(/Cannot open not-a-study: manifest\.json/).waitFor();
      expect(page.url()).not.toContain('study=local');
      // A good one: checked, kept in IndexedDB, the page reloads onto it.
      await Promise.all([page.waitForURL(/study=local/), folder.setInputFiles(good)]);
      expect((await waitForApp(page)).ready).toBe(true);
      const study = () => page.evaluate(() => (window as unknown as ProbeWindow).__atrium.study);
      expect(await study()).toMatchObject({
        label: 'Synthetic phantom (ASD)', // the manifest's own label; the folder's name beside it
        mrPhases: 4,
        mrDims: [24, 20, 16],
      });
      await page.getByText('Folder: picked-study').waitFor();
      // Its ultrasound was never registered (the phantom's package says 'none'): said so, in the
      // ultrasound's section and the header.
      await page.locator('#us-unregistered').waitFor();
      expect(await page.locator('#us-unregistered').innerText()).toMatch(
        /^Not registered to the MR/,
      );
      await page
        .getByText(/resident \([\d.]+ MB on the GPU\) · \d+ bpm · ultrasound not registered$/)
        .waitFor();
      await page.reload(); // still there: the folder's files are in IndexedDB
      expect((await waitForApp(page)).ready).toBe(true);
      expect(await study()).toMatchObject({ label: 'Synthetic phantom (ASD)', mrPhases: 4 });
      expect(log.errors).toEqual([]);
    } finally {
      rmSync(tmp, { recursive: true, force: true });
    }
  });
});
