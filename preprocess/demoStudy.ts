/**
 * The demo study (the default phantom), generated once and cached under .cache/, its ultrasound
 * registered to the MR by the importer's own registration (registerPhantom.ts). The cache key
 * hashes the generator's, the package writer's, the registration's and the rims' definitions'
 * sources, so a change to any of them regenerates it.
 */
import { createHash } from 'node:crypto';
import { existsSync, readdirSync, readFileSync } from 'node:fs';
import { dirname, join, resolve } from 'node:path';
import { fileURLToPath } from 'node:url';
import { writePhantom } from './writePhantom.ts';
import { nodeBackend } from './import/nodeIo.ts';

const repo = resolve(dirname(fileURLToPath(import.meta.url)), '..');

function sourceHash(): string {
  const h = createHash('sha256');
  for (const dir of ['app/shared/phantom', 'app/shared/study', 'app/shared/math']) {
    for (const f of readdirSync(join(repo, dir)).sort())
      h.update(f).update(readFileSync(join(repo, dir, f)));
  }
  // The demo is registered by the importer's own registration.
  // The truth's rims and the manifest's rim landmarks are defined by the planner's own modules.
  for (const f of [
    'preprocess/registerPhantom.ts',
    'preprocess/import/register.ts',
    'app/shared/plan/rims.ts',
    'app/shared/plan/septalFrame.ts',
  ])
    h.update(f).update(readFileSync(join(repo, f)));
  return h.digest('hex').slice(0, 12);
}

export function demoStudyDir(): string {
  return join(repo, '.cache', `phantom-${sourceHash()}`);
}

export async function ensureDemoStudy(log: (s: string) => void = () => undefined): Promise<string> {
  const dir = demoStudyDir();
  if (existsSync(join(dir, 'manifest.json'))) return dir;
  log(`generating the demo phantom study in ${dir} (once, about two minutes on two cores)…`);
  const m = await writePhantom(dir, {}, (done, total) => log(`  ${done}/${total} chunks`), {
    itk: nodeBackend,
    log,
  });
  const r = m.demoRegistration!;
  log(
    `  ultrasound registered (${r.method}, ${r.seconds.toFixed(0)} s): TRE ${r.treMeanMm.toFixed(2)} mm mean, ${r.treMaxMm.toFixed(2)} mm max (unregistered ${r.unregisteredMeanMm.toFixed(1)} mm)`,
  );
  return dir;
}
