/**
 * Once per e2e run: the browser build and the studies (built once and cached by the hash of
 * their inputs: scripts/cache.ts), one static server and one Chromium that every e2e file
 * shares (tests/support/e2e.ts). The server serves the demo at /study/ and every folder of a
 * per-run studies root at /studies/<name>/ — the small study at /studies/small/, and the
 * variants files write there.
 */
import { mkdtemp, rm, symlink } from 'node:fs/promises';
import { tmpdir } from 'node:os';
import { join } from 'node:path';
import type { TestProject } from 'vitest/node';
import { ensureDemoStudy, ensurePhantomStudy } from '../../scripts/demoStudy.ts';
import { ensureWebBuild } from '../../scripts/webBuild.ts';
import { startStaticServer } from '../../scripts/staticServer.ts';
import { SMALL_PHANTOM } from '../../preprocess/import/exportPhantom.ts';
import { launchChromiumServer } from '../support/browser.ts';

export default async function setup(project: TestProject): Promise<() => Promise<void>> {
  const log = (s: string) => process.stderr.write(`${s}\n`);
  await ensureWebBuild(log);
  const demo = await ensureDemoStudy(log);
  const small = await ensurePhantomStudy('small', SMALL_PHANTOM, false, log);
  const studies = await mkdtemp(join(tmpdir(), 'atrium-e2e-studies-'));
  await symlink(small, join(studies, 'small'));
  const server = await startStaticServer({
    webRoot: 'dist/web',
    studyDir: demo,
    studiesRoot: studies,
  });
  const browser = await launchChromiumServer();
  project.provide('studyDir', demo);
  project.provide('smallStudyDir', small);
  project.provide('studiesRoot', studies);
  project.provide('appUrl', server.url);
  project.provide('browserWs', browser.wsEndpoint());
  return async () => {
    await browser.close();
    await server.close();
    await rm(studies, { recursive: true, force: true });
  };
}

declare module 'vitest' {
  export interface ProvidedContext {
    /** The demo study's package folder (20 MR and 14 ultrasound phases, registered). */
    studyDir: string;
    /** The small study (SMALL_PHANTOM: 4 MR and 3 ultrasound phases, coarse, not registered). */
    smallStudyDir: string;
    /** Served at /studies/<name>/ by the shared server: files write their variants here. */
    studiesRoot: string;
    /** The shared static server (the demo at /study/). */
    appUrl: string;
    /** The shared Chromium's endpoint (chromium.connect). */
    browserWs: string;
  }
}
