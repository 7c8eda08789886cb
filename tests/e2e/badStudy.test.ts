/** A damaged study shows a clear error in the page, never a blank canvas. */
import { cp, readFile, rm, writeFile } from 'node:fs/promises';
import { join } from 'node:path';
import { afterAll, beforeAll, describe, expect, inject, it } from 'vitest';
import type { Browser } from 'playwright-core';
import { waitForApp } from '../support/browser.ts';
import { appUrl, sharedBrowser } from '../support/e2e.ts';

let browser: Browser;
const damaged: string[] = [];

beforeAll(async () => {
  browser = await sharedBrowser();
});
afterAll(async () => {
  await browser?.close();
  await Promise.all(damaged.map((d) => rm(d, { recursive: true, force: true })));
});

/**
 * Copy the small study into the shared server's studies, damage it, open the app on it and
 * return the alert text (what is damaged is phase 0 or the manifest: any study shows it).
 */
async function openDamaged(name: string, damage: (dir: string) => Promise<void>): Promise<string> {
  const folder = `damaged-${name}`;
  const dir = join(inject('studiesRoot'), folder);
  damaged.push(dir);
  await cp(inject('smallStudyDir'), dir, { recursive: true });
  await damage(dir);
  const page = await browser.newPage({ viewport: { width: 480, height: 320 } });
  try {
    await page.goto(appUrl({ folder }));
    const state = await waitForApp(page);
    expect(state.ready).toBe(false);
    const alert = page.getByRole('alert');
    await expect.poll(() => alert.isVisible()).toBe(true);
    return (await alert.textContent()) ?? '';
  } finally {
    await page.close();
  }
}

describe('damaged study in the page', () => {
  it('a corrupted phase-0 chunk names the file and the checksum', async () => {
    const text = await openDamaged('corrupt', async (dir) => {
      const f = join(dir, 'chunks/mr-000.gz');
      const bytes = await readFile(f);
      bytes[bytes.length >> 1]! ^= 0xff;
      await writeFile(f, bytes);
    });
    expect(text).toContain('chunks/mr-000.gz');
    expect(text).toContain('checksum mismatch');
  });

  it('a truncated chunk names its size', async () => {
    const text = await openDamaged('truncated', async (dir) => {
      const f = join(dir, 'chunks/mr-000.gz');
      const bytes = await readFile(f);
      await writeFile(f, bytes.subarray(0, bytes.length - 100));
    });
    expect(text).toMatch(/chunks\/mr-000\.gz: is \d+ bytes, the manifest declares \d+/);
  });

  it('a manifest of an unknown version is refused', async () => {
    const text = await openDamaged('version', async (dir) => {
      const m = JSON.parse(await readFile(join(dir, 'manifest.json'), 'utf8'));
      m.version = 99;
      await writeFile(join(dir, 'manifest.json'), JSON.stringify(m));
    });
    expect(text).toContain('manifest.json: unknown version 99');
  });

  it('a missing study says it cannot be read', async () => {
    const text = await openDamaged('missing', (dir) => rm(join(dir, 'manifest.json')));
    expect(text).toContain('manifest.json: cannot be read (HTTP 404)');
  });
});
