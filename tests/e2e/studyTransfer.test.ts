/**
 * The study travels with the session, between separate Chromium processes through the real
 * signaling server: A opens the demo and starts a session (its invite names the study's
 * manifest sha256 and size); B, who has no study at all, is offered the session's, fetches it
 * from A over the sealed WebRTC links, and renders the same phase with the same pixels; a third
 * peer serving damaged chunks is dropped and its files fetched again; a window with another
 * study open is told so and never applies the session's edits.
 */
import type { ProbeSnapshot, ProbeWindow } from '../../app/renderer/probeTypes.ts';
import { cp, mkdtemp, readFile, rm, writeFile } from 'node:fs/promises';
import { tmpdir } from 'node:os';
import { join } from 'node:path';
import { afterAll, beforeAll, describe, expect, inject, it } from 'vitest';
import type { Browser, Page } from 'playwright-core';
import { openStudy } from '../../app/shared/study/reader.ts';
import type { StudyIdentity } from '../../app/shared/study/identity.ts';
import { dirSource } from '../../preprocess/studyFs.ts';
import { startStaticServer, type StaticServer } from '../../scripts/staticServer.ts';
import { compareImages } from '../support/imageCompare.ts';
import {
  callProbe,
  launchChromium,
  waitForApp,
  waitForResident,
  watchConsole,
  type PageLog,
} from '../support/browser.ts';
import { startSignalingProcess, type SignalingProcess } from '../support/signaling.ts';

let signaling: SignalingProcess;
let web: StaticServer;
let studies: string;
let demo: StudyIdentity;
let fragment = '';
const browsers: Browser[] = [];
const logs: PageLog[] = [];

type Transfer = ReturnType<ProbeWindow['__atrium']['studyTransfer']>;
const transfer = (p: Page) => callProbe<Transfer>(p, 'studyTransfer');
/** Wait for a predicate over the page's probe (explicit signal, no sleep). */
async function until(p: Page, body: string, timeout = 120_000) {
  try {
    await p.waitForFunction(
      new Function(`const a = window.__atrium; return !!a && (${body});`) as () => boolean,
      null,
      { timeout, polling: 50 },
    );
  } catch (e) {
    const st = await transfer(p).catch(() => null);
    throw new Error(`never held: ${body}\n${JSON.stringify(st)?.slice(0, 2000)}`, { cause: e });
  }
}

async function open(query: string, hash = fragment): Promise<Page> {
  const b = await launchChromium(); // a separate browser process per peer
  browsers.push(b);
  const page = await b.newPage({ viewport: { width: 640, height: 480 } });
  logs.push(watchConsole(page));
  await page.goto(`${web.url}?probe=1&dpr=1${query}${hash ? `#${hash}` : ''}`);
  return page;
}
const snapshot = (p: Page) => callProbe<ProbeSnapshot>(p, 'snapshot');
const pixels = (s: ProbeSnapshot) => new Uint8Array(Buffer.from(s.pixelsBase64, 'base64'));

let a: Page;

beforeAll(async () => {
  const dir = inject('studyDir');
  demo = (await openStudy(dirSource(dir))).identity;
  // Another valid study: the demo with another heart rate (so another manifest, another id).
  studies = await mkdtemp(join(tmpdir(), 'atrium-studies-'));
  await cp(dir, join(studies, 'other'), { recursive: true });
  const m = JSON.parse(await readFile(join(studies, 'other', 'manifest.json'), 'utf8'));
  m.heartRateBpm = 75;
  await writeFile(join(studies, 'other', 'manifest.json'), JSON.stringify(m));
  signaling = await startSignalingProcess();
  web = await startStaticServer({ webRoot: 'dist/web', studyDir: dir, studiesRoot: studies });
  a = await open('&signal=' + encodeURIComponent(signaling.url), '');
  expect((await waitForApp(a)).ready).toBe(true);
  await a.getByRole('button', { name: 'Start shared session' }).click();
  await a.waitForFunction(() =>
    (document.getElementById('session-editor-link') as HTMLInputElement | null)?.value.includes(
      'study=',
    ),
  );
  const link = await a.locator('#session-editor-link').inputValue();
  fragment = link.slice(link.indexOf('#') + 1);
  await waitForResident(a);
});
afterAll(async () => {
  await Promise.all(browsers.map((x) => x.close()));
  await web?.close();
  signaling?.stop();
  await rm(studies, { recursive: true, force: true });
});

describe('the study travels with the session', () => {
  it('the invite names the study by its manifest sha256 and size', () => {
    const p = new URLSearchParams(fragment);
    expect(p.get('study')).toBe(`${demo.id}.${demo.bytes}`);
  });

  it('a peer without the study is offered it, fetches it from A and renders the same pixels', async () => {
    // Pause the session at one phase: both windows must then show the same image.
    await callProbe(a, 'configure', { position: 7 });
    const b = await open('&study=local:'); // nothing picked: the bug this issue began with
    await b.locator('#study-fetch').waitFor();
    const offer = await b.locator('#study-offer').innerText();
    expect(offer).toContain(demo.id.slice(0, 12));
    expect(offer).toContain('cannot open its own study');
    await b.locator('#study-fetch').click();
    expect((await waitForApp(b)).ready).toBe(true);
    // The first image comes before the last byte.
    const early = await transfer(b);
    await waitForResident(b);
    await until(b, "a.studyTransfer().state === 'done'");
    const t = await transfer(b);
    expect(t.bytesDone).toBe(demo.bytes);
    expect(t.filesDone).toBe(t.files);
    expect(t.refusedFiles).toBe(0);
    expect(early.bytesDone).toBeLessThan(demo.bytes);
    const bStudy = await b.evaluate(() => (window as unknown as ProbeWindow).__atrium.study);
    expect(bStudy?.id).toBe(demo.id);
    // The line follows the transfer's status on its next refresh.
    await expect
      .poll(() => b.locator('#study-transfer').innerText())
      .toContain('every file verified');
    // A served it.
    expect((await transfer(a)).servedBytes).toBeGreaterThanOrEqual(demo.bytes);
    // Same phase, same camera, same pixels.
    await until(
      b,
      'a.collab().scene.playback.phaseAtAnchor === 7 && !a.collab().scene.playback.playing',
    );
    const [sa, sb] = [await snapshot(a), await snapshot(b)];
    expect([sb.width, sb.height]).toEqual([sa.width, sa.height]);
    const st = compareImages(pixels(sb), pixels(sa), sa.background);
    expect(st.nonBackgroundFraction).toBeGreaterThan(0.05); // the heart is in view
    expect(st.maxError).toBeLessThanOrEqual(1);
    // Kept: the library lists it, and the next join opens it from there, fetching nothing.
    expect(await b.locator(`#kept-studies li[data-study="${demo.id}"]`).innerText()).toContain(
      'Remove',
    );
    await until(b, 'a.studyTransfer().kept');
    await b.reload();
    const reopened = await waitForApp(b).catch(async (e: Error) => {
      const shown = await b.evaluate(() => document.body.innerText.slice(0, 1500));
      throw new Error(`${e.message}\n${shown}`);
    });
    expect(reopened.ready).toBe(true);
    expect((await transfer(b)).state).toBe('idle');
    expect(await b.locator('.study-label').innerText()).toContain('Kept study');
    // The user can remove it.
    await b
      .locator(`#kept-studies li[data-study="${demo.id}"]`)
      .getByRole('button', { name: 'Remove' })
      .click();
    await b.locator(`#kept-studies li[data-study="${demo.id}"]`).waitFor({ state: 'detached' });
  });

  it('a peer serving damaged chunks is dropped for the transfer and its files fetched again', async () => {
    const c = await open('');
    expect((await waitForApp(c)).ready).toBe(true);
    await callProbe(c, 'tamperServing', true);
    const d = await open('&study=local:');
    await d.locator('#study-fetch').click();
    expect((await waitForApp(d)).ready).toBe(true);
    await waitForResident(d);
    await until(d, "a.studyTransfer().state === 'done'");
    const t = await transfer(d);
    expect(t.bytesDone).toBe(demo.bytes);
    expect(t.refusedFiles).toBeGreaterThanOrEqual(1);
    expect(t.dropped.some((x) => /do not match the manifest/.test(x.why))).toBe(true);
    expect((await transfer(c)).servedBytes).toBeGreaterThan(0);
    expect(await d.evaluate(() => (window as unknown as ProbeWindow).__atrium.error)).toBeNull();
  });

  it('a study over the window’s budget is refused before anything is fetched', async () => {
    const g = await open('&study=local:&studyBudgetMB=10');
    await g.locator('#study-fetch').waitFor();
    expect(await g.locator('#study-fetch').isDisabled()).toBe(true);
    expect(await g.locator('#study-offer').innerText()).toMatch(/larger than the 10\.0 MB/);
    await g.context().browser()!.close();
  });

  it('a window with another study is told so, and never applies the session’s edits', async () => {
    const e = await open('&study=/studies/other/');
    await e.locator('#study-fetch').waitFor();
    expect(await e.locator('#study-offer').innerText()).toContain('is another study');
    await e.getByRole('button', { name: /without the session/ }).click();
    expect((await waitForApp(e)).ready).toBe(true);
    const c = await callProbe<{ status: { invite: unknown } }>(e, 'collab');
    expect(c.status.invite).toBeNull();
    expect(await e.evaluate(() => location.hash)).toBe('');

    // An older link without the study named: the window joins, but every update of the
    // session's document (bound to the demo) is refused whole.
    const oldLink = new URLSearchParams(fragment);
    oldLink.delete('study');
    const f = await open('&study=/studies/other/', oldLink.toString());
    expect((await waitForApp(f)).ready).toBe(true);
    await until(
      f,
      "a.collab().status.rejectReasons.some((r) => r.includes('another study'))",
      60_000,
    );
    const fc = await callProbe<{ scene: { playback: { phaseAtAnchor: number } } }>(f, 'collab');
    expect(fc.scene.playback.phaseAtAnchor).not.toBe(7);
  });

  it('no page error in any window', () => {
    for (const l of logs) expect(l.errors.filter((x) => !/WebRTC|ICE|ERR_/.test(x))).toEqual([]);
  });
});
