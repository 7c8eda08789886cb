/**
 * npm run phantom -- --out <dir> [--seed N] [--asd MM] [--asd-position central|aortic] [--bpm N]
 * npm run phantom -- --export-inputs <dir> [--seed N] [--asd MM] [--bpm N]
 *   (the phantom as scanner files for npm run import: mr.nii.gz, us/us-NN.mha, labels.nii.gz)
 */
import { fail, parseFlags } from './args.ts';
import { truthPathFor, writePhantom } from '../writePhantom.ts';
import { exportPhantomInputs } from '../import/exportPhantom.ts';
import { ASD_POSITIONS, type AsdPosition } from '../../app/shared/phantom/anatomy.ts';

const { flags } = parseFlags(process.argv.slice(2));
const exportTo = flags.get('export-inputs');
const out =
  flags.get('out') ??
  exportTo ??
  fail(
    'usage: npm run phantom -- --out <dir> [--seed N] [--asd MM] [--asd-position central|aortic] [--bpm N]',
  );
const num = (name: string, def: number, min: number, max: number) => {
  const v = flags.has(name) ? Number(flags.get(name)) : def;
  if (!Number.isFinite(v) || v < min || v > max)
    fail(`--${name} must be a number in [${min}, ${max}]`);
  return v;
};
function asdPosition(v: string): AsdPosition {
  if (!(ASD_POSITIONS as readonly string[]).includes(v))
    fail(`--asd-position must be one of ${ASD_POSITIONS.join(', ')}`);
  return v as AsdPosition;
}
const seed = num('seed', 1, 0, 2 ** 32 - 1);
const t0 = performance.now();
const options = {
  seed,
  heartRateBpm: num('bpm', 70, 30, 200),
  heart: {
    asdDiameterMm: num('asd', 18, 0, 38),
    edvMl: 130,
    esvMl: 52,
    asdPosition: asdPosition(flags.get('asd-position') ?? 'central'),
  },
};
if (exportTo) {
  const e = await exportPhantomInputs(exportTo, options);
  process.stderr.write(
    `wrote ${exportTo}: mr.nii.gz, ${e.us.length} ultrasound volumes in us/, labels.nii.gz, truth.json\n` +
      `import with: npm run import -- --mr ${exportTo}/mr.nii.gz --us ${exportTo}/us --us-times ${e.usTimes.map((t) => +t.toFixed(4)).join(',')} --labels ${exportTo}/labels.nii.gz --bpm ${e.heartRateBpm} --out <dir>\n`,
  );
  process.exit(0);
}
await writePhantom(out, options, (done, total) => {
  process.stderr.write(`\rphantom: ${done}/${total} chunks`);
});
process.stderr.write(
  `\nwrote ${out} and ${truthPathFor(out)} in ${((performance.now() - t0) / 1000).toFixed(1)} s\n`,
);
