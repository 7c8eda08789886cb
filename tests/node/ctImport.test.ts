/**
 * CT as CT (issue 34, item 6): a retrospectively gated CT cine (DICOM, Modality CT, stored
 * values + RescaleIntercept −1024) imports like the MR cine — its phases from the trigger times —
 * with the package saying CT and keeping Hounsfield units on the fixed scale (ctValues.ts), never
 * a window of its own; a single-phase CT (NIfTI in HU, --modality ct) likewise; a contradicting
 * --modality is refused; an "MR" whose values look like HU, or a CT whose values do not, is said.
 */
import { mkdirSync, readFileSync } from 'node:fs';
import { join } from 'node:path';
import { afterAll, describe, expect, it } from 'vitest';
import { CT_VALUES, huOfByte } from '../../app/shared/schema/ctValues.ts';
import { openStudy } from '../../app/shared/study/reader.ts';
import type { Manifest } from '../../app/shared/study/schema.ts';
import { writeDicomSlice } from '../../preprocess/dicomWriter.ts';
import { runImport } from '../../preprocess/import/nodeImport.ts';
import type { Volume } from '../../preprocess/import/volume.ts';
import { writeNifti } from '../../preprocess/import/writeFormats.ts';
import { dirSource } from '../../preprocess/studyFs.ts';
import { runCli } from '../support/cli.ts';
import { tempDir } from '../support/importFixtures.ts';

const { dir, remove } = tempDir();
afterAll(remove);

const N = 28,
  Z = 10,
  PHASES = 4,
  BPM = 64;
const RR_MS = 60_000 / BPM;
/** Trigger times of a retrospectively gated reconstruction: 5 %, 30 %, 55 %, 80 % of R-R. */
const TRIGGER_MS = [0.05, 0.3, 0.55, 0.8].map((f) => f * RR_MS);
const BLOOD_HU = 420,
  MUSCLE_HU = 70,
  AIR_HU = -950,
  BODY_HU = 20;

/** HU at voxel (i, j, k) of phase p: air, a body, a beating ventricle of contrast blood in muscle. */
function hu(i: number, j: number, k: number, p: number): number {
  const r = Math.hypot(i - 13.5, j - 13.5, (k - 4.5) * 2);
  const cavity = 6 - 1.5 * Math.sin((Math.PI * p) / PHASES);
  if (Math.hypot(i - 13.5, j - 13.5) > 13) return AIR_HU;
  if (r < cavity) return BLOOD_HU;
  if (r < cavity + 2.5) return MUSCLE_HU;
  return BODY_HU;
}

function writeCtCine(folder: string, opts: { rescale: boolean }) {
  mkdirSync(folder, { recursive: true });
  for (let p = 0; p < PHASES; p++)
    for (let k = 0; k < Z; k++) {
      const pixels = new Uint16Array(N * N);
      for (let j = 0; j < N; j++)
        for (let i = 0; i < N; i++)
          pixels[j * N + i] = Math.round(hu(i, j, k, p) + (opts.rescale ? 1024 : 1000));
      const n = k * PHASES + p + 1;
      writeDicomSlice(join(folder, `CT-${n}.dcm`), {
        modality: 'CT',
        ...(opts.rescale ? { rescale: { intercept: -1024, slope: 1 } } : {}),
        rows: N,
        columns: N,
        position: [-20, -20, k * 2.5],
        pixelSpacing: [1.5, 1.5],
        sliceThickness: 2.5,
        triggerTimeMs: TRIGGER_MS[p]!,
        heartRateBpm: BPM,
        instance: n,
        seriesDescription: 'cardiac CTA, retrospective',
        pixels,
      });
    }
}

const manifestOf = (out: string) =>
  JSON.parse(readFileSync(join(out, 'manifest.json'), 'utf8')) as Manifest;

describe('CT as CT', () => {
  it('a gated CT cine: the package says CT, keeps HU on the fixed scale, and its phases from the triggers', async () => {
    const folder = join(dir, 'ct-cine');
    writeCtCine(folder, { rescale: true });
    const out = join(dir, 'out-cine');
    const r = await runImport({ mr: [folder], out });
    const m = manifestOf(out);
    expect(m.modalities.mr!.scanner).toBe('CT');
    expect(m.modalities.mr!.values).toEqual(CT_VALUES);
    expect(m.heartRateBpm).toBe(BPM);
    expect(r.mrPhases).toBe(PHASES);
    for (const [p, t] of m.modalities.mr!.phaseTimes.entries())
      expect(t).toBeCloseTo(TRIGGER_MS[p]! / RR_MS, 6);
    expect(r.warnings.join('\n')).not.toMatch(/Hounsfield/);
    // Every voxel's byte stands for its HU within half a step of the scale.
    const study = await openStudy(dirSource(out));
    for (let p = 0; p < PHASES; p++) {
      const bytes = await study.loadChunk('mr', p);
      let worst = 0;
      for (let k = 0; k < Z; k++)
        for (let j = 0; j < N; j++)
          for (let i = 0; i < N; i++) {
            const b = bytes[(k * N + j) * N + i]!;
            worst = Math.max(worst, Math.abs(huOfByte(CT_VALUES, b) - hu(i, j, k, p)));
          }
      expect(worst, `phase ${p}`).toBeLessThanOrEqual(CT_VALUES.step / 2 + 1e-9);
    }
  }, 120_000);

  it('a --modality that contradicts the files is refused; a CT without a rescale to HU is said', async () => {
    const folder = join(dir, 'ct-cine');
    await expect(runImport({ mr: [folder], modality: 'MR', out: join(dir, 'x') })).rejects.toThrow(
      /the files say Modality CT, the import was asked for MR/,
    );
    const raw = join(dir, 'ct-raw');
    writeCtCine(raw, { rescale: false });
    const r = await runImport({ mr: [raw], out: join(dir, 'out-raw') });
    expect(r.warnings.join('\n')).toMatch(/do not look like Hounsfield units/);
  }, 120_000);

  it('a single-phase CT in NIfTI plans as one phase with --modality ct; without it, HU values are said', async () => {
    const data = new Float32Array(N * N * Z);
    for (let k = 0; k < Z; k++)
      for (let j = 0; j < N; j++)
        for (let i = 0; i < N; i++) data[(k * N + j) * N + i] = hu(i, j, k, 0);
    const v: Volume = {
      dims: [N, N, Z],
      spacing: [1.5, 1.5, 2.5],
      voxelToWorld: [1.5, 0, 0, -20, 0, 1.5, 0, -20, 0, 0, 2.5, 0, 0, 0, 0, 1],
      data,
    };
    const file = join(dir, 'ct.nii.gz');
    writeNifti(file, [v]);
    const out = join(dir, 'out-nifti');
    const cli = await runCli('preprocess/cli/import.ts', [
      '--mr',
      file,
      '--modality',
      'ct',
      '--bpm',
      '60',
      '--out',
      out,
    ]);
    expect(cli.code, cli.stderr).toBe(0);
    const m = manifestOf(out);
    expect(m.modalities.mr!.scanner).toBe('CT');
    expect(m.modalities.mr!.phaseTimes).toEqual([0]);
    const bad = await runCli('preprocess/cli/import.ts', [
      '--mr',
      file,
      '--modality',
      'pet',
      '--out',
      join(dir, 'y'),
    ]);
    expect(bad.code).toBe(1);
    expect(bad.stderr).toMatch(/--modality: mr or ct/);
    const asMr = await runImport({ mr: [file], heartRateBpm: 60, out: join(dir, 'out-as-mr') });
    expect(asMr.warnings.join('\n')).toMatch(/look like Hounsfield units.*--modality ct/);
    expect(manifestOf(join(dir, 'out-as-mr')).modalities.mr!.scanner).toBeUndefined();
  }, 120_000);
});
