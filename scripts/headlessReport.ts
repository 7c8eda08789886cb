/**
 * The plan report without a window, shared by `npm run report` and `npm run export`: the app
 * itself in headless Chromium (the same renderer, planner and report code as the Plan report
 * button), the study opened, the session merged from a snapshot (File › Export Session
 * Snapshot… in the desktop app), the report's input taken from the probe, its HTML written by
 * the same pure `reportHtml` the page calls, and its PDF printed by Chromium. Without a session,
 * the study's own plan with the device placed in the defect at the suggested size.
 */
import { readFileSync } from 'node:fs';
import type { ProbeWindow } from '../app/renderer/probe/probeTypes.ts';
import { reportHtml, type ReportInput } from '../app/shared/plan/report.ts';
import { SNAPSHOT_FORMAT } from '../app/main/commands.ts';
import { fail } from '../preprocess/cli/args.ts';
import {
  launchChromium,
  waitForApp,
  waitForResident,
  watchConsole,
} from '../tests/support/browser.ts';
import { startStaticServer } from './staticServer.ts';
import { ensureWebBuild } from './webBuild.ts';

type Page = Awaited<ReturnType<Awaited<ReturnType<typeof launchChromium>>['newPage']>>;

export interface HeadlessReport {
  input: ReportInput;
  html: string;
  pdf: Uint8Array;
  /** One line for the log: the largest defect, the warnings, the suggestion. */
  summary: string;
}

/** A session snapshot file's Yjs update (base64); exits with the reason when it is not one. */
export function readSessionSnapshot(path: string): string {
  let snap: { format?: unknown; yjsUpdate?: unknown };
  try {
    snap = JSON.parse(readFileSync(path, 'utf8')) as typeof snap;
  } catch (e) {
    fail(`--session ${path}: not a readable session snapshot (${(e as Error).message})`);
  }
  if (snap.format !== SNAPSHOT_FORMAT || typeof snap.yjsUpdate !== 'string')
    fail(
      `--session ${path}: not an Atrium session snapshot (format "${SNAPSHOT_FORMAT}" with yjsUpdate)`,
    );
  return snap.yjsUpdate;
}

/**
 * The plan measured (and, without a session, the device placed); its summary line. (The
 * callbacks of page.evaluate run in the page: each names the probe itself.) The app's Send
 * Plan to PACS… test readies its page the same way.
 */
export async function measurePlan(page: Page, session: string | null, log: (s: string) => void) {
  if (session)
    await page.evaluate(
      (b64) => (window as unknown as ProbeWindow).__atrium.loadSession(b64),
      session,
    );
  log('measuring the plan…');
  await page.locator('#plan').scrollIntoViewIfNeeded(); // the plan is measured once it is shown
  await page.waitForFunction(
    () => (window as unknown as ProbeWindow).__atrium.plan().rimSources !== null,
    null,
    {
      timeout: 600_000,
    },
  );
  const plan = await page.evaluate(() => (window as unknown as ProbeWindow).__atrium.plan());
  if (!plan.largest)
    throw new Error(
      `no defect was measured: ${plan.phases?.find((p) => !p.ok)?.reason ?? plan.error}`,
    );
  if (!session) {
    // No session: the device the plan suggests, placed in the defect.
    await page.getByRole('button', { name: 'Place the device in the defect' }).click();
    await page.waitForFunction(
      () => (window as unknown as ProbeWindow).__atrium.device().stored.frame === 'septum',
    );
  }
  const final = await page.evaluate(() => (window as unknown as ProbeWindow).__atrium.plan());
  return `largest defect ${plan.largest.maxDiameterMm.toFixed(1)} mm at phase ${plan.largest.phase + 1}, ${final.warnings.length} fit warning(s), device ${final.suggestion ?? '–'} suggested`;
}

/**
 * Open `study` in the app, merge `session` (a snapshot's update, base64), and return the
 * report's input, HTML and PDF. `author` names the report's author (the app's user name).
 */
export async function headlessReport(o: {
  study: string;
  session: string | null;
  author?: string;
  log: (s: string) => void;
}): Promise<HeadlessReport> {
  await ensureWebBuild(o.log);
  const server = await startStaticServer({ webRoot: 'dist/web', studyDir: o.study });
  const browser = await launchChromium();
  try {
    const page = await browser.newPage({ viewport: { width: 1100, height: 760 } });
    if (o.author)
      await page.addInitScript((name) => localStorage.setItem('atrium.userName', name), o.author);
    const console = watchConsole(page);
    await page.goto(`${server.url}?probe=1&dpr=1&persist=0`);
    const state = await waitForApp(page);
    if (!state.ready) throw new Error(state.error ?? 'the app did not open the study');
    o.log('loading every phase…');
    await waitForResident(page, 600_000);
    const summary = await measurePlan(page, o.session, o.log);
    const input = await page.evaluate(() =>
      (window as unknown as ProbeWindow).__atrium.reportInput(),
    );
    const html = reportHtml(input);
    const doc = await browser.newPage();
    await doc.setContent(html, { waitUntil: 'load' });
    const pdf = await doc.pdf({
      format: 'A4',
      printBackground: true,
      margin: { top: '12mm', bottom: '12mm', left: '10mm', right: '10mm' },
    });
    if (console.errors.length) o.log(`page errors: ${console.errors.join('; ')}`);
    return { input, html, pdf: new Uint8Array(pdf), summary };
  } finally {
    await browser.close();
    await server.close();
  }
}
