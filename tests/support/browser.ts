/**
 * Real Chromium for end-to-end tests: Debian's /usr/bin/chromium (or $CHROMIUM) driven by
 * playwright-core, WebGL2 on SwiftShader. No test contacts any host but loopback.
 */
import type { AtriumProbe, ProbeWindow } from '../../app/renderer/probe/probeTypes.ts';
import { existsSync } from 'node:fs';
import { chromium, type Browser, type BrowserServer, type Page } from 'playwright-core';

export const CHROMIUM = process.env.CHROMIUM ?? '/usr/bin/chromium';

/** The launch options every test and bench uses: Debian's Chromium, SwiftShader WebGL2. */
function launchOptions() {
  if (!existsSync(CHROMIUM))
    throw new Error(
      `Chromium not found at ${CHROMIUM}: install it (apt-get install chromium) or set CHROMIUM`,
    );
  return {
    executablePath: CHROMIUM,
    args: [
      '--no-sandbox',
      '--disable-background-networking',
      '--enable-unsafe-swiftshader',
      '--use-angle=swiftshader',
      '--ignore-gpu-blocklist',
      '--force-device-scale-factor=1',
    ],
  };
}

/** A Chromium process of this caller's own (a peer that must be a separate browser process). */
export function launchChromium(): Promise<Browser> {
  return chromium.launch(launchOptions());
}

/** A Chromium that other processes connect to (the e2e run's shared one: globalSetup.ts). */
export function launchChromiumServer(): Promise<BrowserServer> {
  return chromium.launchServer(launchOptions());
}

export interface PageLog {
  errors: string[];
}

/** Collect console errors and uncaught exceptions of a page. */
export function watchConsole(page: Page): PageLog {
  const log: PageLog = { errors: [] };
  page.on('console', (m) => {
    if (m.type() === 'error') log.errors.push(m.text());
  });
  page.on('pageerror', (e) => log.errors.push(`pageerror: ${e.message}`));
  return log;
}

/** Wait for the app's explicit ready/error signal, never a sleep. */
export async function waitForApp(
  page: Page,
  timeout = 90_000,
): Promise<{ ready: boolean; error: string | null }> {
  await page.waitForFunction(
    () => {
      const a = (window as unknown as ProbeWindow).__atrium;
      return a && (a.ready || a.error);
    },
    null,
    { timeout, polling: 100 },
  );
  return page.evaluate(() => {
    const a = (window as unknown as ProbeWindow).__atrium;
    return { ready: a.ready, error: a.error };
  });
}

/** Call a function of the page's read-only probe: window.__atrium[fn](...args). */
export function callProbe<T>(page: Page, fn: string, ...args: unknown[]): Promise<T> {
  return page.evaluate(
    ([f, a]) =>
      (window as unknown as Record<string, Record<string, (...x: unknown[]) => unknown>>).__atrium![
        f as string
      ]!(...(a as unknown[])) as T,
    [fn, args] as const,
  );
}

/**
 * A camera for the probe's setCamera: at `position`, looking at `target`, z up; `lens`, the field
 * of view (degrees) and, where given, the near and far planes (mm).
 */
export const zUpCamera = (
  position: number[],
  target: number[],
  lens: { fov: number; near?: number; far?: number },
): Parameters<AtriumProbe['setCamera']>[0] => ({ position, target, up: [0, 0, 1], ...lens });

/** Wait for the app's signal that every phase of every channel is resident on the GPU. */
export async function waitForResident(page: Page, timeout = 120_000): Promise<void> {
  await page.waitForFunction(() => (window as unknown as ProbeWindow).__atrium.allResident, null, {
    timeout,
  });
}

/** A page's collaboration state, as its probe reports it. */
export const collabOf = (p: Page) =>
  p.evaluate(() => (window as unknown as ProbeWindow).__atrium.collab());

/**
 * Wait until a predicate over a page's collaboration state (`c`) holds — an explicit signal,
 * no sleep; the state is printed when it never does.
 */
export async function untilCollab(p: Page, body: string, timeout = 30_000): Promise<void> {
  try {
    // A function, not a string: the page's CSP forbids eval, and a function is called by the
    // DevTools protocol instead.
    await p.waitForFunction(
      new Function(`const c = window.__atrium.collab(); return ${body};`) as () => boolean,
      null,
      { timeout, polling: 20 },
    );
  } catch (e) {
    const state = await collabOf(p).catch(() => null);
    throw new Error(`never held: ${body}\n${JSON.stringify(state)?.slice(0, 3000)}`, { cause: e });
  }
}
