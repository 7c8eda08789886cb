/**
 * The benchmark's side-by-side: the native elastix command-line program (Debian's `elastix`
 * package, elastix 5.0.1 against ITK 5.2, multi-threaded) behind the importer's ItkBackend, so
 * registerRigid and propagateMasks run unchanged with the same parameter maps as with
 * @itk-wasm/elastix. Each call writes the two images as MetaImage (itk-wasm's writer, so the
 * geometry is ITK's own), the maps as elastix parameter files, runs `elastix`, and reads back
 * TransformParameters.<i>.txt. The wall time includes those files and the process start: what a
 * user calling the tool would pay.
 */
import { execFileSync, spawnSync } from 'node:child_process';
import { mkdtempSync, readFileSync, rmSync, writeFileSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join } from 'node:path';
import { writeImageNode } from '@itk-wasm/image-io';
import type { ItkBackend, ParameterMap } from '../../preprocess/import/io.ts';

/** `elastix --version`'s line, or null where the program is not installed. */
export function nativeElastixVersion(): string | null {
  const r = spawnSync('elastix', ['--version'], { encoding: 'utf8' });
  if (r.error || r.status !== 0) return null;
  return r.stdout.trim().split('\n')[0] ?? null;
}

const isNumber = (s: string) => /^[-+]?(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?$/.test(s);

/** A parameter map as an elastix parameter file: `(Name value …)`, strings quoted. */
export function toParameterFile(pm: ParameterMap): string {
  return Object.entries(pm)
    .map(
      ([k, vs]) =>
        `(${k} ${vs.map((v) => (isNumber(v) ? v : `"${v.replace(/"/g, '')}"`)).join(' ')})`,
    )
    .join('\n');
}

/** An elastix parameter file (a TransformParameters.<i>.txt) as a map of string arrays. */
export function parseParameterFile(text: string): ParameterMap {
  const pm: ParameterMap = {};
  for (const raw of text.split('\n')) {
    const line = raw.replace(/\/\/.*$/, '').trim();
    const m = /^\((\w+)\s*(.*)\)$/.exec(line);
    if (!m) continue;
    const values = [...m[2]!.matchAll(/"([^"]*)"|(\S+)/g)].map((v) => v[1] ?? v[2]!);
    pm[m[1]!] = values;
  }
  return pm;
}

/**
 * elastix 5.0.1 lacks the FinalLinearInterpolator component (5.1 added it); its B-spline
 * resampler of order 1, which the importer's maps already ask for, is the same interpolation.
 */
function for501(pm: ParameterMap): ParameterMap {
  return pm.ResampleInterpolator?.[0] === 'FinalLinearInterpolator'
    ? {
        ...pm,
        ResampleInterpolator: ['FinalBSplineInterpolator'],
        FinalBSplineInterpolationOrder: ['1'],
      }
    : pm;
}

/**
 * The ItkBackend with elastix run natively; reading and default parameter maps stay with `base`
 * (itk-wasm), so both backends start from identical maps.
 */
export function nativeBackend(base: ItkBackend, threads: number): ItkBackend {
  return {
    ...base,
    async elastix(pms, fixed, moving) {
      const dir = mkdtempSync(join(tmpdir(), 'atrium-elastix-'));
      try {
        await writeImageNode(fixed, join(dir, 'fixed.mha'));
        await writeImageNode(moving, join(dir, 'moving.mha'));
        const args = ['-f', 'fixed.mha', '-m', 'moving.mha', '-out', '.'];
        pms.forEach((pm, i) => {
          writeFileSync(join(dir, `p${i}.txt`), toParameterFile(for501(pm)));
          args.push('-p', `p${i}.txt`);
        });
        args.push('-threads', String(threads));
        try {
          execFileSync('elastix', args, { cwd: dir, stdio: 'pipe', maxBuffer: 1 << 26 });
        } catch (e) {
          const logText = (() => {
            try {
              return readFileSync(join(dir, 'elastix.log'), 'utf8');
            } catch {
              return String(e);
            }
          })();
          throw new Error(`native elastix failed: ${logText.slice(-600)}`);
        }
        return pms.map((_, i) =>
          parseParameterFile(readFileSync(join(dir, `TransformParameters.${i}.txt`), 'utf8')),
        );
      } finally {
        rmSync(dir, { recursive: true, force: true });
      }
    },
    transformix() {
      return Promise.reject(new Error('the native side-by-side resamples with bspline.ts'));
    },
  };
}
