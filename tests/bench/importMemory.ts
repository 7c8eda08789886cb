/**
 * npm run bench:memory: the importer's peak memory (issue: real scanners' data). Each case runs
 * `runImport` in a fresh Node process and reports that process's peak resident set
 * (`process.resourceUsage().maxRSS`), its time and the budget's estimate from the headers:
 *   - the default import: the default phantom as scanner files (4D MR NIfTI, 14 ultrasound
 *     MetaImages, the ED label map: registration and propagation);
 *   - the largest accepted input: an MR-only 4D int16 NIfTI of 256³ voxels × the most phases
 *     the default budget (3 GiB) accepts;
 *   - one phase more: refused from the headers, before any voxel is read.
 * Writes docs/bench/memory.{json,md} and the README block.
 *   --child <json>   (internal) run one import and print its measurements
 */
import { execFileSync } from 'node:child_process';
import { createWriteStream, mkdirSync, readFileSync, rmSync } from 'node:fs';
import { once } from 'node:events';
import { createGzip } from 'node:zlib';
import { join } from 'node:path';
import { exportPhantomInputs, importInputsOf } from '../../preprocess/import/exportPhantom.ts';
import { runImport, type ImportOptions } from '../../preprocess/import/nodeImport.ts';
import { DEFAULT_MEMORY_BUDGET, estimateImportBytes } from '../../preprocess/import/pipeline.ts';
import { writeNifti } from '../../preprocess/import/writeFormats.ts';
import { environment, publishReport, table, writeBenchJson } from './benchSupport.ts';

const MiB = 1024 ** 2;

if (process.argv[2] === '--child') {
  const opt = JSON.parse(process.argv[3]!) as ImportOptions;
  const t0 = performance.now();
  let outcome = 'imported';
  try {
    await runImport(opt);
  } catch (e) {
    outcome = `refused: ${(e as Error).message.slice(0, 140)}`;
  }
  process.stdout.write(
    JSON.stringify({
      peakRssMiB: process.resourceUsage().maxRSS / 1024,
      seconds: (performance.now() - t0) / 1000,
      outcome,
    }),
  );
  process.exit(0);
}

const log = (s: string) => process.stderr.write(`${s}\n`);
const dir = '.cache/bench-memory';
rmSync(dir, { recursive: true, force: true });
mkdirSync(dir, { recursive: true });

function child(opt: ImportOptions): { peakRssMiB: number; seconds: number; outcome: string } {
  const out = execFileSync(
    process.execPath,
    [
      'node_modules/tsx/dist/cli.mjs',
      'tests/bench/importMemory.ts',
      '--child',
      JSON.stringify(opt),
    ],
    { encoding: 'utf8', maxBuffer: 1 << 20, stdio: ['ignore', 'pipe', 'inherit'] },
  );
  return JSON.parse(out) as { peakRssMiB: number; seconds: number; outcome: string };
}

/**
 * A 4D int16 NIfTI of `phases` × n³ voxels, streamed through gzip a phase at a time: a blood
 * pool and a wall on a noisy background, so the windowing has a real histogram.
 */
async function bigNifti(file: string, n: number, phases: number): Promise<void> {
  const tiny = join(dir, 'tiny.nii');
  writeNifti(tiny, [
    {
      dims: [1, 1, 1],
      spacing: [1.2, 1.2, 1.2],
      voxelToWorld: [1.2, 0, 0, 0, 0, 1.2, 0, 0, 0, 0, 1.2, 0, 0, 0, 0, 1],
      data: new Float32Array(1),
    },
  ]);
  const h = readFileSync(tiny).subarray(0, 352);
  h.writeInt16LE(4, 40);
  [n, n, n, phases].forEach((d, i) => h.writeInt16LE(d, 42 + 2 * i));
  h.writeInt16LE(4, 70); // int16
  h.writeInt16LE(16, 72);
  const gz = createGzip({ level: 1 });
  const sink = gz.pipe(createWriteStream(file));
  gz.write(h);
  let seed = 1;
  for (let k = 0; k < phases; k++) {
    const frame = new Int16Array(n * n * n);
    const r = n * (0.25 + 0.03 * Math.sin((2 * Math.PI * k) / phases));
    for (let z = 0, i = 0; z < n; z++)
      for (let y = 0; y < n; y++)
        for (let x = 0; x < n; x++, i++) {
          const d = Math.hypot(x - n / 2, y - n / 2, z - n / 2);
          seed = (seed * 1103515245 + 12345) >>> 0;
          const noise = (seed >>> 16) % 60;
          frame[i] = (d < r ? 900 : d < r + 6 ? 250 : 80) + noise;
        }
    if (!gz.write(Buffer.from(frame.buffer))) await once(gz, 'drain');
  }
  gz.end();
  await once(sink, 'finish');
}

const rows: {
  case: string;
  voxels: number;
  estimateMiB: number;
  peakRssMiB: number;
  seconds: number;
  outcome: string;
}[] = [];

log('exporting the default phantom as scanner files…');
const inputs = await exportPhantomInputs(join(dir, 'phantom'));
const phantomOut = join(dir, 'phantom-out');
{
  const r = child({ ...importInputsOf(inputs), out: phantomOut });
  const { readImagePath } = await import('../../preprocess/import/nodeImport.ts');
  const mr = await readImagePath(inputs.mr[0]!);
  const us = (await Promise.all(inputs.us.map(readImagePath))).flat();
  const voxels = [...mr, ...us].reduce((a, v) => a + v.data.length, 0);
  const est = estimateImportBytes(
    [{ size: [...mr[0]!.dims, mr.length] }, ...us.map((v) => ({ size: [...v.dims] }))],
    mr[0]!.data.length,
    1,
  );
  rows.push({
    case: 'default import (phantom: MR, 14 US, labels)',
    voxels,
    estimateMiB: est / MiB,
    ...r,
  });
  log(`default import: ${r.peakRssMiB.toFixed(0)} MiB peak, ${r.seconds.toFixed(1)} s`);
}

const N = 256;
const per = N ** 3;
// The most phases of 256³ the default budget accepts (one 4D file: its estimate, as the importer's).
let phases = 1;
while (estimateImportBytes([{ size: [N, N, N, phases + 1] }], 0, 1) <= DEFAULT_MEMORY_BUDGET)
  phases++;
for (const [label, k] of [
  [`largest accepted: MR only, int16 ${N}³ × ${phases} phases`, phases],
  [`one phase more: ${N}³ × ${phases + 1}`, phases + 1],
] as const) {
  const file = join(dir, `big-${k}.nii.gz`);
  log(`writing ${file} (${((per * k * 2) / MiB).toFixed(0)} MiB of int16)…`);
  await bigNifti(file, N, k);
  const r = child({ mr: [file], heartRateBpm: 70, out: join(dir, `big-${k}-out`) });
  rows.push({
    case: label,
    voxels: per * k,
    estimateMiB: estimateImportBytes([{ size: [N, N, N, k] }], 0, 1) / MiB,
    ...r,
  });
  log(`${label}: ${r.peakRssMiB.toFixed(0)} MiB peak, ${r.seconds.toFixed(1)} s — ${r.outcome}`);
  rmSync(file, { force: true });
  rmSync(join(dir, `big-${k}-out`), { recursive: true, force: true });
}

const env = environment('–', 'none (Node, CPU)');
/** The cases' table: in full (docs), or with the outcome's first word only (the README). */
const memoryTable = (full: boolean) =>
  table(
    ['case', 'input voxels (M)', 'budget estimate (MiB)', 'peak RSS (MiB)', 'seconds', 'outcome'],
    rows.map((r) => [
      r.case,
      r.voxels / 1e6,
      Math.round(r.estimateMiB),
      Math.round(r.peakRssMiB),
      r.seconds,
      full ? r.outcome : r.outcome.split(':')[0]!,
    ]),
  );
const md = [
  '# Import memory (`npm run bench:memory`)',
  '',
  `Machine: ${env.machine}; Node ${env.node}; ${env.date.slice(0, 10)}. Each case in a fresh Node process; peak = its maxRSS (the whole process: V8, itk-wasm's WebAssembly memory, the voxels).`,
  '',
  memoryTable(true),
  '',
].join('\n');
writeBenchJson('memory', { environment: env, budgetBytes: DEFAULT_MEMORY_BUDGET, rows }, 1);
publishReport('memory', md, [
  `Import memory (\`npm run bench:memory\`, ${env.machine}; peak RSS of a fresh Node process per import; the budget is ${DEFAULT_MEMORY_BUDGET / 1024 ** 3} GiB, checked from the headers):`,
  '',
  memoryTable(false),
]);
