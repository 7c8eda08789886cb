/** npm run screenshot: docs/screenshot.png of the app on the demo study, in real Chromium. */
import { ensureDemoStudy } from '../preprocess/demoStudy.ts';
import { launchChromium, waitForApp } from '../tests/support/browser.ts';
import { startStaticServer } from './staticServer.ts';
import { execFileSync } from 'node:child_process';

execFileSync(process.execPath, ['node_modules/vite/bin/vite.js', 'build', '--logLevel', 'warn'], {
  stdio: 'inherit',
});
const server = await startStaticServer({ webRoot: 'dist/web', studyDir: await ensureDemoStudy() });
const browser = await launchChromium();
try {
  const page = await browser.newPage({ viewport: { width: 1100, height: 680 } });
  await page.goto(`${server.url}?dpr=1`);
  const state = await waitForApp(page);
  if (!state.ready) throw new Error(state.error ?? 'not ready');
  await page.screenshot({ path: 'docs/screenshot.png' });
  process.stdout.write('wrote docs/screenshot.png\n');
} finally {
  await browser.close();
  await server.close();
}
