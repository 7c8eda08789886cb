/**
 * Built artefacts (the web bundle, the demo and test studies) cached outside the work tree by
 * the hash of their inputs, so a fresh clone on a machine that built them before reuses them
 * and a change to any input builds them anew: a stale artefact is never used, because its key
 * is the hash of what made it, never a timestamp.
 *
 * Where: $ATRIUM_CACHE, else $XDG_CACHE_HOME/atrium, else ~/.cache/atrium.
 */
import { createHash } from 'node:crypto';
import { existsSync, readdirSync, readFileSync, statSync } from 'node:fs';
import { mkdir, rename, rm, writeFile } from 'node:fs/promises';
import { homedir } from 'node:os';
import { dirname, join, relative, resolve } from 'node:path';
import { fileURLToPath } from 'node:url';

export const REPO = resolve(dirname(fileURLToPath(import.meta.url)), '..');

/** The cache's root folder (created on first use). */
export function cacheRoot(): string {
  if (process.env.ATRIUM_CACHE) return resolve(process.env.ATRIUM_CACHE);
  return join(process.env.XDG_CACHE_HOME || join(homedir(), '.cache'), 'atrium');
}

/** Every file under the given repo-relative folders or files, sorted, repo-relative. */
export function filesUnder(...paths: string[]): string[] {
  const out: string[] = [];
  const walk = (rel: string) => {
    const abs = join(REPO, rel);
    if (!existsSync(abs)) return;
    if (statSync(abs).isDirectory())
      for (const e of readdirSync(abs).sort()) walk(rel ? `${rel}/${e}` : e);
    else out.push(rel);
  };
  for (const p of paths) walk(p);
  return [...new Set(out)].sort();
}

/**
 * The repo's source files a module loads, by esbuild's import graph (npm packages excluded:
 * package-lock.json stands for them in the key).
 */
export async function moduleInputs(entry: string): Promise<string[]> {
  const { build } = await import('esbuild');
  const r = await build({
    entryPoints: [join(REPO, entry)],
    absWorkingDir: REPO,
    bundle: true,
    write: false,
    metafile: true,
    platform: 'node',
    format: 'esm',
    packages: 'external',
    logLevel: 'silent',
  });
  return Object.keys(r.metafile.inputs)
    .map((f) => relative(REPO, resolve(REPO, f)))
    .sort();
}

/** sha256 (first 16 hex digits) of the files' repo-relative names and bytes, and of `extra`. */
export function hashInputs(files: readonly string[], extra: readonly string[] = []): string {
  const h = createHash('sha256');
  for (const f of files)
    h.update(`${f}\0`)
      .update(readFileSync(join(REPO, f)))
      .update('\0');
  for (const e of extra) h.update(`${e}\0`);
  return h.digest('hex').slice(0, 16);
}

/**
 * The cached artefact `name-key`, built by `make(dir)` into a temporary folder first and moved
 * into place whole, so a build that dies halfway never looks finished; two builders racing
 * both finish and one result stays.
 */
export async function cachedArtefact(
  name: string,
  key: string,
  make: (dir: string) => Promise<void>,
): Promise<{ dir: string; built: boolean }> {
  const dir = join(cacheRoot(), `${name}-${key}`);
  if (existsSync(join(dir, '.complete'))) return { dir, built: false };
  const tmp = `${dir}.tmp-${process.pid}-${Date.now()}`;
  await rm(tmp, { recursive: true, force: true });
  await mkdir(tmp, { recursive: true });
  try {
    await make(tmp);
    await writeFile(join(tmp, '.complete'), `${new Date().toISOString()}\n`);
    await rm(dir, { recursive: true, force: true });
    await rename(tmp, dir).catch(async (e: NodeJS.ErrnoException) => {
      // Another builder finished first: its result is as good as ours.
      if (!existsSync(join(dir, '.complete'))) throw e;
    });
  } finally {
    await rm(tmp, { recursive: true, force: true });
  }
  await prune(name, KEEP);
  return { dir, built: true };
}

/** How many builds of each artefact stay (other branches' sources, the build before). */
const KEEP = 3;

/** Remove all but the `keep` newest finished builds of `name` (and any abandoned temporary one). */
async function prune(name: string, keep: number): Promise<void> {
  const root = cacheRoot();
  const mine = readdirSync(root).filter((d) => d.startsWith(`${name}-`));
  const done = mine
    .filter((d) => existsSync(join(root, d, '.complete')))
    .map((d) => ({ d, t: statSync(join(root, d, '.complete')).mtimeMs }))
    .sort((a, b) => b.t - a.t);
  const stale = [
    ...done.slice(keep).map((x) => x.d),
    // A temporary folder of a build that died more than a day ago.
    ...mine.filter(
      (d) => d.includes('.tmp-') && Date.now() - statSync(join(root, d)).mtimeMs > 86_400_000,
    ),
  ];
  await Promise.all(stale.map((d) => rm(join(root, d), { recursive: true, force: true })));
}
