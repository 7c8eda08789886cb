/**
 * The browser build in dist/web, built by vite once per set of inputs and cached outside the
 * work tree (scripts/cache.ts): the key hashes every file of the renderer, the shared code,
 * the shaders, the in-app importer and the export (Send Plan to PACS…), the build's
 * configuration and the lockfile. dist/web is a
 * copy of the cached build, marked with its key, so it is refreshed when the key changes.
 */
import { execFileSync } from 'node:child_process';
import { existsSync, readFileSync } from 'node:fs';
import { cp, rm, writeFile } from 'node:fs/promises';
import { join } from 'node:path';
import { cachedArtefact, filesUnder, hashInputs, REPO } from './cache.ts';

const INPUTS = [
  'app/renderer',
  'app/shared',
  'shaders',
  'preprocess/import',
  'preprocess/export',
  'vite.config.ts',
  'tsconfig.base.json',
  'tsconfig.web.json',
  'package-lock.json',
];
const MARK = '.atrium-build';

/** Make dist/web the browser build of the sources as they are; returns its folder. */
export async function ensureWebBuild(log: (s: string) => void = () => undefined): Promise<string> {
  const key = hashInputs(filesUnder(...INPUTS));
  const out = join(REPO, 'dist/web');
  const mark = join(out, MARK);
  if (existsSync(mark) && readFileSync(mark, 'utf8').trim() === key) return out;
  const { dir, built } = await cachedArtefact('web', key, async (tmp) => {
    log(`building the renderer (${key})…`);
    execFileSync(
      process.execPath,
      ['node_modules/vite/bin/vite.js', 'build', '--logLevel', 'warn', '--outDir', tmp],
      { cwd: REPO, stdio: 'inherit' },
    );
  });
  if (!built) log(`the renderer's build ${key} is cached in ${dir}`);
  await rm(out, { recursive: true, force: true });
  await cp(dir, out, { recursive: true, filter: (src) => !src.endsWith('/.complete') });
  await writeFile(mark, `${key}\n`);
  return out;
}
