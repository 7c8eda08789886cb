/**
 * The e2e files' common set-up: the run's shared Chromium and static server (started once by
 * tests/e2e/globalSetup.ts), the app's URL on a study, one page of the app ready to test.
 * A peer that must be a browser process of its own (WebRTC between processes) launches one
 * with launchChromium instead.
 */
import { mkdtemp, rm } from 'node:fs/promises';
import { basename, join } from 'node:path';
import { expect, inject } from 'vitest';
import { chromium, type Browser, type Page } from 'playwright-core';
import { waitForApp, waitForResident, watchConsole, type PageLog } from './browser.ts';

/** A connection to the run's shared Chromium; its close() closes this connection's pages only. */
export function sharedBrowser(): Promise<Browser> {
  return chromium.connect(inject('browserWs'));
}

/**
 * Which study a page opens: the demo (20 MR + 14 ultrasound phases, registered), the small one
 * (4 + 3 phases on coarse grids: for tests whose point is not the demo's anatomy or size), or a
 * folder the test wrote under inject('studiesRoot').
 */
export type StudyRef = 'demo' | 'small' | { folder: string };

/** The app on the shared server with the probe at DPR 1, on `study`, plus `query` (`&a=b…`). */
export function appUrl(study: StudyRef = 'demo', query = ''): string {
  const name = study === 'demo' ? '' : study === 'small' ? 'small' : study.folder;
  return `${inject('appUrl')}?probe=1&dpr=1${name ? `&study=./studies/${name}/` : ''}${query}`;
}

export interface AppPage {
  browser: Browser;
  page: Page;
  log: PageLog;
}

/**
 * One page of the app in the shared Chromium, ready (and with every phase resident when
 * `resident`); `browser.close()` in the file's afterAll closes it.
 */
export async function openApp(opts: {
  viewport: { width: number; height: number };
  study?: StudyRef;
  query?: string;
  resident?: boolean;
}): Promise<AppPage> {
  const browser = await sharedBrowser();
  const page = await browser.newPage({ viewport: opts.viewport });
  const log = watchConsole(page);
  await page.goto(appUrl(opts.study, opts.query));
  const state = await waitForApp(page);
  expect(state.error, 'the app opens its study').toBeNull();
  if (opts.resident) await waitForResident(page);
  return { browser, page, log };
}

/**
 * A folder of the calling file's own under the shared server's studies (served at
 * /studies/<folder>/): where it writes its variants; `ref(name)` opens its sub-folder `name`.
 */
export async function ownStudies(prefix: string): Promise<{
  dir: string;
  ref(name: string): StudyRef;
  remove(): Promise<void>;
}> {
  const dir = await mkdtemp(join(inject('studiesRoot'), `${prefix}-`));
  const folder = basename(dir);
  return {
    dir,
    ref: (name) => ({ folder: `${folder}/${name}` }),
    remove: () => rm(dir, { recursive: true, force: true }),
  };
}
