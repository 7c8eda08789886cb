/** npm run phantom -- --out <dir> [--seed N] [--asd MM] [--bpm N] */
import { fail, parseFlags } from './args.ts';
import { truthPathFor, writePhantom } from '../writePhantom.ts';

const { flags } = parseFlags(process.argv.slice(2));
const out =
  flags.get('out') ?? fail('usage: npm run phantom -- --out <dir> [--seed N] [--asd MM] [--bpm N]');
const num = (name: string, def: number, min: number, max: number) => {
  const v = flags.has(name) ? Number(flags.get(name)) : def;
  if (!Number.isFinite(v) || v < min || v > max)
    fail(`--${name} must be a number in [${min}, ${max}]`);
  return v;
};
const seed = num('seed', 1, 0, 2 ** 32 - 1);
const t0 = performance.now();
await writePhantom(
  out,
  {
    seed,
    heartRateBpm: num('bpm', 70, 30, 200),
    heart: { asdDiameterMm: num('asd', 18, 0, 38), edvMl: 130, esvMl: 52 },
  },
  (done, total) => {
    process.stderr.write(`\rphantom: ${done}/${total} chunks`);
  },
);
process.stderr.write(
  `\nwrote ${out} and ${truthPathFor(out)} in ${((performance.now() - t0) / 1000).toFixed(1)} s\n`,
);
