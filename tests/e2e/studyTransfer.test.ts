/**
 * The study travels with the session, between separate Chromium processes through the real
 * signaling server: A opens a study (the small one: what travels is the point, not the anatomy) and starts a session (its invite names the study's
 * manifest sha256 and size); B, who has no study at all, is offered the session's, fetches it
 * from A over the sealed WebRTC links, and renders the same phase with the same pixels; a third
 * peer serving damaged chunks is dropped and its files fetched again; a window with another
 * study open is told so and never applies the session's edits.
 */
import type { ProbeSnapshot, ProbeWindow } from '../../app/renderer/probe/probeTypes.ts';
import { cp, readFile, writeFile } from 'node:fs/promises';
import { join } from 'node:path';
import { afterAll, beforeAll, describe, expect, inject, it } from 'vitest';
import type { Browser, Page } from 'playwright-core';
import { openStudy } from '../../app/shared/study/reader.ts';
import type { StudyIdentity } from '../../app/shared/study/identity.ts';
import { dirSource } from '../../preprocess/studyFs.ts';
import { appUrl, ownStudies, type StudyRef } from '../support/e2e.ts';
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
let own: Awaited<ReturnType<typeof ownStudies>>;
let served: StudyIdentity;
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

/** A peer in a browser process of its own, on `study` (the small one unless `query` names one). */
async function open(query: string, hash = fragment, study?: StudyRef): Promise<Page> {
  const b = await launchChromium(); // a separate browser process per peer
  browsers.push(b);
  const page = await b.newPage({ viewport: { width: 640, height: 480 } });
  logs.push(watchConsole(page));
  const ref = study ?? (query.includes('&study=') ? 'demo' : 'small'); // 'demo': no study of ours
  await page.goto(`${appUrl(ref, query)}${hash ? `#${hash}` : ''}`);
  return page;
}
const snapshot = (p: Page) => callProbe<ProbeSnapshot>(p, 'snapshot');
const pixels = (s: ProbeSnapshot) => new Uint8Array(Buffer.from(s.pixelsBase64, 'base64'));

let a: Page;
/** The phase the session pauses at (the small study has 4). */
const PHASE = 2;

beforeAll(async () => {
  const dir = inject('smallStudyDir');
  served = (await openStudy(dirSource(dir))).identity;
  // Another valid study: the same with another heart rate (so another manifest, another id).
  own = await ownStudies('transfer');
  await cp(dir, join(own.dir, 'other'), { recursive: true });
  const m = JSON.parse(await readFile(join(own.dir, 'other', 'manifest.json'), 'utf8'));
  m.heartRateBpm = 75;
  await writeFile(join(own.dir, 'other', 'manifest.json'), JSON.stringify(m));
  signaling = await startSignalingProcess();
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
  signaling?.stop();
  await own?.remove();
});

describe('the study travels with the session', () => {
  it('the invite names the study by its manifest sha256 and size', () => {
    const p = new URLSearchParams(fragment);
    expect(p.get('study')).toBe(`${served.id}.${served.bytes}`);
  });

  it('a peer without the study is offered it, fetches it from A and renders the same pixels', async () => {
    // Pause the session at one phase: both windows must then show the same image.
    await callProbe(a, 'configure', { position: PHASE });
    const b = await open('&study=local:'); // nothing picked: the bug this issue began with
    await b.locator('#study-fetch').waitFor();
    const offer = await b.locator('#study-offer').innerText();
    expect(offer).toContain(served.id.slice(0, 12));
    expect(offer).toContain('cannot open its own study');
    await b.locator('#study-fetch').click();
    expect((await waitForApp(b)).ready).toBe(true);
    // The first image comes before the last byte.
    const early = await transfer(b);
    await waitForResident(b);
    await until(b, "a.studyTransfer().state === 'done'");
    const t = await transfer(b);
    expect(t.bytesDone).toBe(served.bytes);
    expect(t.filesDone).toBe(t.files);
    expect(t.refusedFiles).toBe(0);
    expect(early.bytesDone).toBeLessThan(served.bytes);
    const bStudy = await b.evaluate(() => (window as unknown as ProbeWindow).__atrium.study);
    expect(bStudy?.id).toBe(served.id);
    // The colleague sees which study it fetched: its name and shape, not only a checksum.
    expect(await b.locator('.study-label').innerText()).toMatch(
      /^Synthetic phantom \(ASD\) · \d+ MR phases, \d+ ultrasound, \d+ bpm \(from the session’s peers\)$/,
    );
    // The line follows the transfer's status on its next refresh.
    await expect
      .poll(() => b.locator('#study-transfer').innerText())
      .toContain('every file verified');
    // A served it.
    expect((await transfer(a)).servedBytes).toBeGreaterThanOrEqual(served.bytes);
    // Same phase, same camera, same pixels.
    await until(
      b,
      `a.collab().scene.playback.phaseAtAnchor === ${PHASE} && !a.collab().scene.playback.playing`,
    );
    const [sa, sb] = [await snapshot(a), await snapshot(b)];
    expect([sb.width, sb.height]).toEqual([sa.width, sa.height]);
    const st = compareImages(pixels(sb), pixels(sa), sa.background);
    expect(st.nonBackgroundFraction).toBeGreaterThan(0.05); // the heart is in view
    expect(st.maxError).toBeLessThanOrEqual(1);
    // Kept: the library lists it, and the next join opens it from there, fetching nothing.
    expect(await b.locator(`#kept-studies li[data-study="${served.id}"]`).innerText()).toContain(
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
    expect(await b.locator('.study-label').innerText()).toContain(
      'fetched from a session earlier, kept on this machine',
    );
    // The user can remove it.
    await b
      .locator(`#kept-studies li[data-study="${served.id}"]`)
      .getByRole('button', { name: 'Remove' })
      .click();
    await b.locator(`#kept-studies li[data-study="${served.id}"]`).waitFor({ state: 'detached' });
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
    expect(t.bytesDone).toBe(served.bytes);
    expect(t.refusedFiles).toBeGreaterThanOrEqual(1);
    expect(t.dropped.some((x) => /do not match the manifest/.test(x.why))).toBe(true);
    expect((await transfer(c)).servedBytes).toBeGreaterThan(0);
    expect(await d.evaluate(() => (window as unknown as ProbeWindow).__atrium.error)).toBeNull();
  });

  it('a study over the window’s budget is refused before anything is fetched', async () => {
    const budgetMb = (served.bytes / 2e6).toFixed(1); // half the study
    const g = await open(`&study=local:&studyBudgetMB=${budgetMb}`);
    await g.locator('#study-fetch').waitFor();
    expect(await g.locator('#study-fetch').isDisabled()).toBe(true);
    expect(await g.locator('#study-offer').innerText()).toContain(`larger than the ${budgetMb} MB`);
    await g.context().browser()!.close();
  });

  it('a window with another study is told so, and never applies the session’s edits', async () => {
    const e = await open('', fragment, own.ref('other'));
    await e.locator('#study-fetch').waitFor();
    expect(await e.locator('#study-offer').innerText()).toContain('is another study');
    await e.getByRole('button', { name: /without the session/ }).click();
    expect((await waitForApp(e)).ready).toBe(true);
    const c = await callProbe<{ status: { invite: unknown } }>(e, 'collab');
    expect(c.status.invite).toBeNull();
    expect(await e.evaluate(() => location.hash)).toBe('');

    // An older link without the study named: the window joins, but every update of the
    // session's document (bound to the served study) is refused whole.
    const oldLink = new URLSearchParams(fragment);
    oldLink.delete('study');
    const f = await open('', oldLink.toString(), own.ref('other'));
    expect((await waitForApp(f)).ready).toBe(true);
    await until(
      f,
      "a.collab().status.rejectReasons.some((r) => r.includes('another study'))",
      60_000,
    );
    const fc = await callProbe<{ scene: { playback: { phaseAtAnchor: number } } }>(f, 'collab');
    expect(fc.scene.playback.phaseAtAnchor).not.toBe(PHASE);
  });

  it('no page error in any window', () => {
    for (const l of logs) expect(l.errors.filter((x) => !/WebRTC|ICE|ERR_/.test(x))).toEqual([]);
  });
});
