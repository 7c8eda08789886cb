/**
 * The demo study (the default phantom), generated once and cached outside the work tree
 * (scripts/cache.ts), its ultrasound registered to the MR by the importer's own registration
 * (preprocess/registerPhantom.ts). The key hashes every source file the generator loads (its
 * import graph: the phantom, the package writer, the registration, the rims' definitions…), the
 * lockfile (itk-wasm's elastix is part of the result) and the options, so a change to any of
 * them regenerates it and a stale study is never used.
 *
 * The package is `<artefact>/study/`, its truth file `<artefact>/study.truth.json` beside it
 * (preprocess/writePhantom.ts truthPathFor).
 */
import { join } from 'node:path';
import type { PhantomOptions } from '../app/shared/phantom/phantom.ts';
import { writePhantom } from '../preprocess/writePhantom.ts';
import { nodeBackend } from '../preprocess/import/nodeIo.ts';
import { cachedArtefact, hashInputs, moduleInputs } from './cache.ts';

type Log = (s: string) => void;

/**
 * A phantom study, cached: `name` says what it is for, `options` override the phantom's
 * (grids, phase counts), `register` runs the importer's registration as for the demo.
 */
export async function ensurePhantomStudy(
  name: string,
  options: Partial<PhantomOptions>,
  register: boolean,
  log: Log = () => undefined,
  about = '',
): Promise<string> {
  const inputs = [...(await moduleInputs('preprocess/writePhantom.ts')), 'package-lock.json'];
  const key = hashInputs(inputs, [JSON.stringify(options), String(register)]);
  const { dir } = await cachedArtefact(name, key, async (tmp) => {
    log(`generating the ${name} study in ${join(tmp, 'study')} (once${about})…`);
    const m = await writePhantom(
      join(tmp, 'study'),
      options,
      (done, total) => {
        if (done === total || done % Math.ceil(total / 10) === 0) log(`  ${done}/${total} chunks`);
      },
      register ? { itk: nodeBackend, log } : undefined,
    );
    const r = m.demoRegistration;
    if (r) {
      log(
        `  ultrasound registered (${r.method}, ${r.seconds.toFixed(0)} s): TRE ${r.treMeanMm.toFixed(2)} mm mean, ${r.treMaxMm.toFixed(2)} mm max (unregistered ${r.unregisteredMeanMm.toFixed(1)} mm)`,
      );
      // The study every test and bench stands on: a registration off its truth is not cached.
      if (!(r.treMeanMm <= MAX_DEMO_TRE_MM))
        throw new Error(
          `the ${name} study's ultrasound registered ${r.treMeanMm.toFixed(2)} mm from its truth (at most ${MAX_DEMO_TRE_MM} mm): not kept`,
        );
    }
  });
  return join(dir, 'study');
}

/** The phantom studies' registration must land within this of the truth (mean TRE, mm). */
export const MAX_DEMO_TRE_MM = 2;

/** The demo study (20 MR and 14 ultrasound phases, registered): its package folder. */
export function ensureDemoStudy(log: Log = () => undefined): Promise<string> {
  return ensurePhantomStudy(
    'phantom',
    {},
    true,
    log,
    '; registering its ultrasound takes most of it',
  );
}
