/**
 * The demo study (the default phantom), generated once and cached under .cache/. The cache key
 * hashes the generator's and the package writer's sources, so a change to either regenerates it.
 */
import { createHash } from 'node:crypto';
import { existsSync, readdirSync, readFileSync } from 'node:fs';
import { dirname, join, resolve } from 'node:path';
import { fileURLToPath } from 'node:url';
import { writePhantom } from './writePhantom.ts';

const repo = resolve(dirname(fileURLToPath(import.meta.url)), '..');

function sourceHash(): string {
  const h = createHash('sha256');
  for (const dir of ['app/shared/phantom', 'app/shared/study', 'app/shared/math']) {
    for (const f of readdirSync(join(repo, dir)).sort())
      h.update(f).update(readFileSync(join(repo, dir, f)));
  }
  return h.digest('hex').slice(0, 12);
}

export function demoStudyDir(): string {
  return join(repo, '.cache', `phantom-${sourceHash()}`);
}

export async function ensureDemoStudy(log: (s: string) => void = () => undefined): Promise<string> {
  const dir = demoStudyDir();
  if (existsSync(join(dir, 'manifest.json'))) return dir;
  log(`generating the demo phantom study in ${dir} (once, one to two minutes on two cores)…`);
  await writePhantom(dir, {}, (done, total) => log(`  ${done}/${total} chunks`));
  return dir;
}
