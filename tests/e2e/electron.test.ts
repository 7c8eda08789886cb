/**
 * Smoke test of the desktop shell under the real Electron binary, where it exists. Machines that
 * cannot download it skip with the reason printed.
 */
import { execFileSync } from 'node:child_process';
import { describe, expect, inject, it } from 'vitest';
import { _electron } from 'playwright-core';
import { electronBinary } from '../../scripts/electronBinary.ts';
import { waitForApp } from '../support/browser.ts';

const electron = electronBinary();

describe('Electron window', () => {
  it('opens the demo study in a sandboxed, isolated window', async (ctx) => {
    if ('missing' in electron) {
      console.log(`SKIPPED Electron smoke test: ${electron.missing}`);
      ctx.skip(electron.missing);
      return;
    }
    execFileSync(process.execPath, ['--import', 'tsx', 'scripts/buildMain.ts'], {
      stdio: 'inherit',
    });
    const app = await _electron.launch({
      executablePath: electron.path,
      args: [
        'app/main/dist/main.js',
        `--study=${inject('studyDir')}`,
        '--probe=1',
        '--no-sandbox',
        '--enable-unsafe-swiftshader',
      ],
    });
    try {
      const page = await app.firstWindow();
      const state = await waitForApp(page);
      expect(state.error).toBeNull();
      const probe = await page.evaluate(() => ({
        require: typeof (globalThis as { require?: unknown }).require,
        process: typeof (globalThis as { process?: unknown }).process,
        host: (globalThis as { atriumHost?: { kind: string } }).atriumHost?.kind,
      }));
      expect(probe).toEqual({ require: 'undefined', process: 'undefined', host: 'electron' });
      const menu = await app.evaluate(({ Menu }) =>
        Menu.getApplicationMenu()?.items.map((i) => i.label),
      );
      expect(menu).toEqual(expect.arrayContaining(['File', 'Edit', 'View']));
      const csp = await page.evaluate(async () =>
        (await fetch(location.href)).headers.get('content-security-policy'),
      );
      expect(csp).toContain("default-src 'self'");
      await page.evaluate(() => (location.href = 'https://example.invalid/'));
      expect(page.url()).toMatch(/^atrium:\/\/app\//);
    } finally {
      await app.close();
    }
  });
});
