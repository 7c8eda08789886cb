/**
 * An echo stored in its own frame (issue 34): the phantom's ultrasound written with its frame
 * rotated 40° and shifted 60 mm from the MR's (and, apart, shifted 250 mm: no overlap at all),
 * imported with no starting alignment, registers within 2 mm of the truth's landmarks — the
 * importer finds the start (preprocess/import/usInit.ts) and says so. The given start
 * (`--us-init`) is parsed strictly, and the command line takes it.
 */
import { readFileSync, writeFileSync } from 'node:fs';
import { join } from 'node:path';
import { beforeAll, describe, expect, it } from 'vitest';
import { identity, invertAffine, multiply } from '../../app/shared/math/mat4.ts';
import {
  exportPhantomInputs,
  SMALL_PHANTOM,
  tre,
  type PhantomInputs,
} from '../../preprocess/import/exportPhantom.ts';
import { runImport } from '../../preprocess/import/nodeImport.ts';
import { parseUsInit } from '../../preprocess/import/usInitFile.ts';
import { runCli } from '../support/cli.ts';
import { frameMove as move, movedUltrasound as moved } from '../support/usFrame.ts';
import { tempDir } from '../support/importFixtures.ts';

const { dir } = tempDir();
let inputs: PhantomInputs;
beforeAll(async () => {
  inputs = await exportPhantomInputs(join(dir, 'in'), SMALL_PHANTOM);
}, 120_000);

const movedUltrasound = (name: string, T0: number[]) => moved(inputs, dir, name, T0);
const frameMove = (rx: number, rz: number, shift: [number, number, number]) =>
  move(inputs, rx, rz, shift);

describe('an echo in its own frame', () => {
  it('rotated 40° and shifted 60 mm, or shifted 250 mm: registered within 2 mm with no start given, and said', async () => {
    for (const [name, T0] of [
      ['rot40-shift60', await frameMove(0, 40, [60, 0, 0])],
      ['rot40x-shift60', await frameMove(40, 0, [0, 60, 0])],
      ['shift250', await frameMove(0, 0, [250, 0, 0])],
    ] as const) {
      const us = await movedUltrasound(name, T0);
      // The move is real: from the moved frame as written, the landmarks are far off.
      expect(tre(T0, inputs.truth).mean, name).toBeGreaterThan(30);
      const r = await runImport({
        mr: inputs.mr,
        us,
        usTimes: inputs.usTimes,
        heartRateBpm: inputs.heartRateBpm,
        out: join(dir, `out-${name}`),
      });
      // The transform found maps the moved frame; composed with the move, the original's.
      const e = tre(multiply(r.usToMr[0]!, T0), inputs.truth);
      expect(e.mean, name).toBeLessThan(2);
      for (const m of r.usToMr)
        expect(tre(multiply(m, T0), inputs.truth).mean, name).toBeLessThan(2);
      expect(r.warnings.join('\n'), name).toMatch(
        /own frame did not place it on the MR: registered from centres aligned/,
      );
    }
  }, 300_000);

  it('files already in one frame start from the identity, with no warning', async () => {
    const r = await runImport({
      mr: inputs.mr,
      us: inputs.us,
      usTimes: inputs.usTimes,
      heartRateBpm: inputs.heartRateBpm,
      out: join(dir, 'out-plain'),
    });
    expect(tre(identity(), inputs.truth).mean).toBeGreaterThan(5); // the misregistration is real
    expect(tre(r.usToMr[0]!, inputs.truth).mean).toBeLessThan(2);
    expect(r.warnings.join('\n')).not.toMatch(/own frame/);
    expect(r.warnings.join('\n')).not.toMatch(/heart rate/);
    // Without --bpm: the NIfTI cine's own time step gives the rate, never an assumed one
    // (tests/node/heartRate.test.ts: files without a rate are refused).
    const bare = await runImport({ mr: inputs.mr, out: join(dir, 'out-no-bpm') });
    expect(bare.warnings.join('\n')).not.toMatch(/heart rate/);
    const m = JSON.parse(readFileSync(join(dir, 'out-no-bpm', 'manifest.json'), 'utf8')) as {
      heartRateBpm: number;
    };
    expect(m.heartRateBpm).toBe(inputs.heartRateBpm);
  }, 120_000);

  it('--us-init: a rigid 4×4 is taken, from a file, and anything else is refused by name', async () => {
    const T0 = await frameMove(0, 40, [60, 0, 0]);
    // The inverse of the move is the start a user who knows the frame would give.
    const us = await movedUltrasound('cli', T0);
    const start = join(dir, 'start.json');
    writeFileSync(start, JSON.stringify(invertAffine(T0)));
    const out = join(dir, 'out-cli');
    const ok = await runCli('preprocess/cli/import.ts', [
      '--mr',
      inputs.mr[0]!,
      '--us',
      us.join(','),
      '--us-times',
      inputs.usTimes.join(','),
      '--bpm',
      String(inputs.heartRateBpm),
      '--us-init',
      start,
      '--out',
      out,
    ]);
    expect(ok.code, ok.stderr).toBe(0);
    expect(ok.stderr).not.toMatch(/own frame/); // the given start was used
    const manifest = JSON.parse(readFileSync(join(out, 'manifest.json'), 'utf8')) as object;
    expect(manifest).toBeTruthy();
    for (const [text, re] of [
      ['[1,0,0]', /16 finite numbers/],
      [JSON.stringify([2, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1]), /not orthonormal/],
      [JSON.stringify([-1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1]), /mirrors/],
      [JSON.stringify([1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 1, 1]), /last row/],
      ['1 0 0 0 0 1 0 0 0 0 1 0 0 0 0 NaN', /16 finite numbers/],
    ] as const)
      expect(() => parseUsInit(text), text).toThrow(re);
    expect(parseUsInit('1 0 0 5, 0 1 0 0, 0 0 1 0, 0 0 0 1')[3]).toBe(5);
    const bad = join(dir, 'bad.json');
    writeFileSync(bad, '[1,2]');
    const refused = await runCli('preprocess/cli/import.ts', [
      '--mr',
      inputs.mr[0]!,
      '--us',
      us.join(','),
      '--us-init',
      bad,
      '--out',
      join(dir, 'out-bad'),
    ]);
    expect(refused.code).toBe(1);
    expect(refused.stderr).toContain(`--us-init ${bad}: 16 finite numbers are needed`);
  }, 180_000);
});
