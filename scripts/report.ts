/**
 * npm run report -- [--study <dir>] [--session <session.atrium.json>] [--out <plan.html>] [--pdf <plan.pdf>]
 *
 * The plan report without a window: the app itself in headless Chromium (the same renderer,
 * planner and report code as the Plan report button), the study opened, the session merged from
 * a snapshot (File › Export Session Snapshot… in the desktop app), the HTML written, and its
 * PDF printed by Chromium. Without --study, the demo phantom; without --session, the study's
 * own plan with the device placed in the defect at the suggested size.
 */
import { mkdirSync, readFileSync, writeFileSync } from 'node:fs';
import { dirname, resolve } from 'node:path';
import type { ProbeWindow } from '../app/renderer/probe/probeTypes.ts';
import { ensureDemoStudy } from './demoStudy.ts';
import { fail, parseFlags } from '../preprocess/cli/args.ts';
import {
  launchChromium,
  waitForApp,
  waitForResident,
  watchConsole,
} from '../tests/support/browser.ts';
import { startStaticServer } from './staticServer.ts';

import { SNAPSHOT_FORMAT } from '../app/main/commands.ts';
import { ensureWebBuild } from './webBuild.ts';
const { flags } = parseFlags(process.argv.slice(2));
const log = (s: string) => process.stderr.write(`${s}\n`);
const out = resolve(flags.get('out') ?? 'plan-report.html');
const pdfPath = resolve(flags.get('pdf') ?? out.replace(/\.html?$/i, '') + '.pdf');
let session: string | null = null;
if (flags.has('session')) {
  const path = resolve(flags.get('session')!);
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
  session = snap.yjsUpdate;
}
const study = flags.has('study') ? resolve(flags.get('study')!) : await ensureDemoStudy(log);

await ensureWebBuild((s) => process.stderr.write(`${s}\n`));
const server = await startStaticServer({ webRoot: 'dist/web', studyDir: study });
const browser = await launchChromium();
try {
  const page = await browser.newPage({ viewport: { width: 1100, height: 760 } });
  const console = watchConsole(page);
  await page.goto(`${server.url}?probe=1&dpr=1&persist=0`);
  const state = await waitForApp(page);
  if (!state.ready) throw new Error(state.error ?? 'the app did not open the study');
  log('loading every phase…');
  await waitForResident(page, 600_000);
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
  const html = await page.evaluate(() => (window as unknown as ProbeWindow).__atrium.report());
  const final = await page.evaluate(() => (window as unknown as ProbeWindow).__atrium.plan());
  mkdirSync(dirname(out), { recursive: true });
  mkdirSync(dirname(pdfPath), { recursive: true });
  writeFileSync(out, html);
  const doc = await browser.newPage();
  await doc.setContent(html, { waitUntil: 'load' });
  writeFileSync(
    pdfPath,
    await doc.pdf({
      format: 'A4',
      printBackground: true,
      margin: { top: '12mm', bottom: '12mm', left: '10mm', right: '10mm' },
    }),
  );
  if (console.errors.length) log(`page errors: ${console.errors.join('; ')}`);
  log(
    `wrote ${out} (${(html.length / 1024).toFixed(0)} KB) and ${pdfPath}: largest defect ${plan.largest.maxDiameterMm.toFixed(1)} mm at phase ${plan.largest.phase + 1}, ${final.warnings.length} fit warning(s), device ${final.suggestion ?? '–'} suggested`,
  );
} finally {
  await browser.close();
  await server.close();
}
