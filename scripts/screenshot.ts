/**
 * npm run screenshot: docs/screenshot.png of the app on the demo study, docs/views/*.png of its
 * standard views, docs/screenshot-slices.png of the slice layout with the device in the defect,
 * docs/screenshot-plan.png of the Closure plan with the device following the septum, and
 * docs/screenshot-import.png of the Import section while an import of the phantom's scanner
 * files runs in its Web Worker — real Chromium.
 */
import type { ProbeWindow } from '../app/renderer/probe/probeTypes.ts';
import { ensureDemoStudy } from './demoStudy.ts';
import {
  launchChromium,
  waitForApp,
  waitForResident,
  zUpCamera,
} from '../tests/support/browser.ts';
import { startStaticServer } from './staticServer.ts';
import { existsSync, mkdtempSync, rmSync } from 'node:fs';
import { runImport } from '../preprocess/import/nodeImport.ts';
import { tmpdir } from 'node:os';
import { join } from 'node:path';
import { exportPhantomInputs, SMALL_PHANTOM } from '../preprocess/import/exportPhantom.ts';
import { createHeart } from '../app/shared/phantom/anatomy.ts';
import { axisToQuaternion } from '../app/shared/occluder/pose.ts';
import { mkdirSync } from 'node:fs';
import { ensureWebBuild } from './webBuild.ts';

await ensureWebBuild((s) => process.stderr.write(`${s}\n`));
const server = await startStaticServer({ webRoot: 'dist/web', studyDir: await ensureDemoStudy() });
const browser = await launchChromium();
try {
  const page = await browser.newPage({ viewport: { width: 1100, height: 680 } });
  await page.goto(`${server.url}?probe=1&dpr=1`);
  const state = await waitForApp(page);
  if (!state.ready) throw new Error(state.error ?? 'not ready');
  await waitForResident(page, 300_000);
  // A left anterior oblique view, the chambers enhanced by their masks.
  await page.evaluate(
    (pose) => (window as unknown as ProbeWindow).__atrium.setCamera(pose),
    zUpCamera([330, -520, 180], [5, 8, 5], { fov: 30, near: 0.5, far: 3000 }),
  );
  await page.evaluate(() => (window as unknown as ProbeWindow).__atrium.snapshot());
  await page.screenshot({ path: 'docs/screenshot.png' });
  process.stdout.write('wrote docs/screenshot.png\n');

  // The standard views, the 3D view alone, from the study's own masks.
  const probe = <T>(fn: string, ...args: unknown[]) =>
    page.evaluate(
      ([f, a]) =>
        (window as unknown as Record<string, Record<string, (...x: unknown[]) => T>>).__atrium![
          f as string
        ]!(...(a as unknown[])),
      [fn, args] as const,
    );
  mkdirSync('docs/views', { recursive: true });
  await page.setViewportSize({ width: 860, height: 560 });
  for (const id of ['la-en-face', 'ra-en-face', 'four-chamber', 'short-axis']) {
    process.stdout.write(`${await probe<string>('standardView', id)}\n`);
    await probe('snapshot');
    await page.locator('#viewport').screenshot({ path: `docs/views/${id}.png` });
  }
  process.stdout.write('wrote docs/views/*.png\n');
  // The slice layout: the device in the defect (its axis along the septal normal), the oblique
  // slice across its axis (en face, in the septal plane), the left atrium seen en face.
  const septum = createHeart(0).septum;
  await page.setViewportSize({ width: 1400, height: 820 });
  await probe('configure', {
    occluder: {
      visible: true,
      pose: {
        position: septum.center,
        rotation: axisToQuaternion([...septum.normal] as [number, number, number]),
        scale: 1,
      },
    },
  });
  await page.getByRole('button', { name: 'Show slice views' }).click();
  await page.getByLabel('Oblique slice').selectOption('across the axis (en face)');
  await probe('standardView', 'la-en-face');
  const drawn = await page.evaluate(
    () => (window as unknown as ProbeWindow).__atrium.slices().drawn,
  );
  await probe('setCrosshair', septum.center); // the orthogonal slices through the defect
  await page.waitForFunction(
    (n) => (window as unknown as ProbeWindow).__atrium.slices().drawn > n,
    drawn,
  );
  await probe('snapshot');
  await page.screenshot({ path: 'docs/screenshot-slices.png' });
  process.stdout.write('wrote docs/screenshot-slices.png\n');
  await page.getByRole('button', { name: 'Hide slice views' }).click();

  // The Closure plan: the device placed in the defect, following the septum, at end-systole.
  await page.waitForFunction(
    () => (window as unknown as ProbeWindow).__atrium.plan().rimSources !== null,
    null,
    { timeout: 300_000 },
  );
  await page.setViewportSize({ width: 1280, height: 900 });
  await page.getByRole('button', { name: 'Place the device in the defect' }).click();
  await probe('configure', { position: 7 });
  await probe('standardView', 'ra-en-face');
  await page.locator('#plan').evaluate((e) => e.scrollIntoView({ block: 'start' }));
  await probe('snapshot');
  await page.screenshot({ path: 'docs/screenshot-plan.png' });
  process.stdout.write('wrote docs/screenshot-plan.png\n');
  await page.setViewportSize({ width: 1100, height: 680 });

  // A real cine study without masks (the shared Sunnybrook patient, where it is), opened with
  // the MR table from its own histogram.
  const sunnybrook = process.env.SUNNYBROOK_DICOM ?? '../shared/data/sunnybrook/SCD0000101/dicom';
  if (existsSync(sunnybrook)) {
    const sb = mkdtempSync(join(tmpdir(), 'atrium-shot-sb-'));
    try {
      await runImport({ mr: [sunnybrook], out: join(sb, 'study'), label: 'Sunnybrook short axis' });
      const sbServer = await startStaticServer({
        webRoot: 'dist/web',
        studyDir: join(sb, 'study'),
      });
      const p2 = await browser.newPage({ viewport: { width: 1000, height: 700 } });
      await p2.goto(`${sbServer.url}?probe=1&dpr=1&persist=0`);
      await waitForApp(p2);
      await waitForResident(p2, 300_000);
      await p2.evaluate(() => (window as unknown as ProbeWindow).__atrium.snapshot());
      await p2.screenshot({ path: 'docs/screenshot-sunnybrook.png' });
      await p2.close();
      await sbServer.close();
      process.stdout.write('wrote docs/screenshot-sunnybrook.png\n');
    } finally {
      rmSync(sb, { recursive: true, force: true });
    }
  }

  const dir = mkdtempSync(join(tmpdir(), 'atrium-shot-'));
  try {
    const inputs = await exportPhantomInputs(dir, SMALL_PHANTOM);
    const section = page.locator('section[aria-label="Import"]');
    await page.getByLabel('MR image files').setInputFiles(inputs.mr);
    await page.getByLabel('Ultrasound files').setInputFiles(inputs.us);
    await page.getByLabel('End-diastolic labels').setInputFiles([inputs.labels!]);
    await page.getByRole('button', { name: 'Import', exact: true }).click();
    await page.waitForFunction(
      () =>
        /propagate segmentation — \d+ % about/.test(
          document.querySelector('.import-status')?.textContent ?? '',
        ),
      null,
      { timeout: 120_000 },
    );
    await section.screenshot({ path: 'docs/screenshot-import.png' });
    await page.getByRole('button', { name: 'Cancel import' }).click();
    process.stdout.write('wrote docs/screenshot-import.png\n');
  } finally {
    rmSync(dir, { recursive: true, force: true });
  }
} finally {
  await browser.close();
  await server.close();
}
