/**
 * The heart rate is the data's or the user's, never made up (issue 34, item 4): a 4D NIfTI,
 * NRRD or MetaImage cine's rate from its time step (one R-R over its frames), a step that spans
 * no cardiac cycle refused unless `--bpm` says it is one, files with no rate refused asking for
 * it (`need: 'heartRate'`), a DICOM cine's from NominalInterval or its trigger times, and the
 * first phase's trigger delay kept in the package's phase times.
 */
import { mkdirSync, readFileSync, writeFileSync } from 'node:fs';
import { join } from 'node:path';
import { describe, expect, it } from 'vitest';
import type { Manifest } from '../../app/shared/study/schema.ts';
import { inspectImage } from '../../preprocess/import/formats.ts';
import { runImport, type ImportOptions } from '../../preprocess/import/nodeImport.ts';
import { nodeFile } from '../../preprocess/import/nodeIo.ts';
import { failureOf, ImportError, type Volume } from '../../preprocess/import/volume.ts';
import { writeNifti } from '../../preprocess/import/writeFormats.ts';
import { writeDicomSlice } from '../support/dicomWriter.ts';
import { importDir, small } from '../support/importFixtures.ts';

const { dir } = importDir();

/** `n` frames of the small volume, each its own (so no frame is another's copy). */
const frames = (n: number): Volume[] =>
  Array.from({ length: n }, (_, k) =>
    small(Float32Array.from({ length: 120 }, (_, i) => (i + k) % 17)),
  );

/** The small volume's frames as voxel bytes (float32, little endian), for the text headers. */
const voxels = (n: number) => Buffer.concat(frames(n).map((v) => Buffer.from(v.data.buffer)));

/** A 4D NIfTI whose pixdim[4] is `step` in the unit xyzt_units' time bits give (8 s, 16 ms). */
function nifti(name: string, n: number, step: number, timeUnit: number): string {
  const f = join(dir, name);
  writeNifti(f, frames(n));
  const b = readFileSync(f);
  b.writeFloatLE(step, 92);
  b.writeUInt8(2 | timeUnit, 123); // mm, and the time unit
  writeFileSync(f, b);
  return f;
}

let outs = 0;
const imported = async (o: Omit<ImportOptions, 'out'>) => {
  const out = join(dir, `out-${outs++}`);
  const r = await runImport({ ...o, out });
  const m = JSON.parse(readFileSync(join(out, 'manifest.json'), 'utf8')) as Manifest;
  return { r, m, warnings: r.warnings.join('\n') };
};
const refusal = async (o: Omit<ImportOptions, 'out'>) => {
  const e = await runImport({ ...o, out: join(dir, `out-${outs++}`) }).catch((x: unknown) => x);
  expect(e).toBeInstanceOf(ImportError);
  return e as ImportError;
};

describe('a 4D image file: its time step gives the rate', () => {
  it('NIfTI: 20 frames 0.0375 s apart (in seconds or in milliseconds) are 80 bpm', async () => {
    for (const f of [nifti('s.nii', 20, 0.0375, 8), nifti('ms.nii', 20, 37.5, 16)]) {
      const { m, warnings } = await imported({ mr: [f] });
      expect(m.heartRateBpm, f).toBe(80);
      expect(warnings, f).not.toMatch(/heart rate/);
    }
    // The user's rate over the file's where they differ by over 10 %, both named.
    const { m, warnings } = await imported({ mr: [join(dir, 's.nii')], heartRateBpm: 60 });
    expect(m.heartRateBpm).toBe(60);
    expect(warnings).toMatch(/given heart rate \(60 bpm\) differs from the MR's own \(80 bpm/);
  }, 60_000);

  it('NIfTI: TR 2.5 s × 10 frames (arterial spin labelling) is no cardiac cycle: refused, or a cine at --bpm', async () => {
    const asl = nifti('asl.nii', 10, 2.5, 8);
    const e = await refusal({ mr: [asl] });
    expect(e.step).toBe('read MR');
    expect(e.file).toBe('asl.nii');
    expect(e.problem).toMatch(
      /time step 2\.5 s \(pixdim\[4\]\) × 10 frames span 25 s \(2\.4 bpm\), not one cardiac cycle.*--bpm N/,
    );
    expect(e.need).toBe('heartRate');
    const { m, warnings } = await imported({ mr: [asl], heartRateBpm: 60 });
    expect(m.heartRateBpm).toBe(60);
    expect(warnings).toMatch(
      /asl\.nii: .*not one cardiac cycle.*imported as a cine at the given 60 bpm/,
    );
  }, 60_000);

  it('NIfTI of unknown time unit, and 3D files one per phase: refused for want of the rate, taken with --bpm', async () => {
    const unknown = nifti('unknown.nii', 20, 0.0375, 0);
    const phases = [0, 1, 2].map((k) => {
      const f = join(dir, `phase-${k}.nii`);
      writeNifti(f, [frames(3)[k]!]);
      return f;
    });
    for (const mr of [[unknown], phases]) {
      const e = await refusal({ mr });
      expect(e.step).toBe('read MR');
      expect(e.problem).toMatch(/^no heart rate in the MR's files/);
      expect(e.problem).toMatch(/--bpm N on the command line.*"Heart rate" field/);
      expect(e.need).toBe('heartRate');
      // The marker crosses a worker boundary as plain data.
      expect(structuredClone(failureOf(e)).need).toBe('heartRate');
      const { m, warnings } = await imported({ mr, heartRateBpm: 72 });
      expect(m.heartRateBpm).toBe(72);
      expect(warnings).not.toMatch(/heart rate/);
    }
  }, 60_000);

  it('NRRD (its 4th spacings in ms) and MetaImage (no unit: the one reading in range) give the rate', async () => {
    const nrrd = (name: string, fields: string[]) => {
      const f = join(dir, name);
      const header = ['NRRD0004', 'type: float', 'dimension: 4', 'sizes: 6 5 4 20', ...fields];
      const text = [...header, 'endian: little', 'encoding: raw', '', ''].join('\n');
      writeFileSync(f, Buffer.concat([Buffer.from(text, 'latin1'), voxels(20)]));
      return f;
    };
    const cineNrrd = nrrd('cine.nrrd', [
      'kinds: domain domain domain time',
      'spacings: 1.5 2 2.5 37.5',
      'units: "mm" "mm" "mm" "ms"',
    ]);
    expect((await imported({ mr: [cineNrrd] })).m.heartRateBpm).toBe(80);
    // A 3D space and a 4th axis without a direction (which this image-io build cannot read):
    // the header's step all the same.
    const spaced = nrrd('spaced.nrrd', [
      'space: left-posterior-superior',
      'space directions: (1.5,0,0) (0,2,0) (0,0,2.5) none',
      'kinds: domain domain domain time',
      'spacings: nan nan nan 0.0375',
      'units: "" "" "" "s"',
    ]);
    expect((await inspectImage(await nodeFile(spaced))).frameStep).toEqual({
      value: 0.0375,
      unit: 's',
      field: 'the 4th spacings',
    });
    const mha = (name: string, step: number) => {
      const f = join(dir, name);
      const header = [
        'ObjectType = Image',
        'NDims = 4',
        'BinaryData = True',
        'BinaryDataByteOrderMSB = False',
        'CompressedData = False',
        'Offset = -4 -5 -5 0',
        `ElementSpacing = 1.5 2 2.5 ${step}`,
        'DimSize = 6 5 4 20',
        'ElementType = MET_FLOAT',
        'ElementDataFile = LOCAL',
        '',
      ].join('\n');
      writeFileSync(f, Buffer.concat([Buffer.from(header, 'latin1'), voxels(20)]));
      return f;
    };
    const inS = await imported({ mr: [mha('s.mha', 0.0375)] });
    expect(inS.m.heartRateBpm).toBe(80);
    expect(inS.warnings).toMatch(/ElementSpacing 0\.0375 has no unit: read as seconds/);
    expect((await imported({ mr: [mha('ms.mha', 37.5)] })).m.heartRateBpm).toBe(80);
    // 1 s or 1 ms × 20 frames: 3 or 3000 bpm, neither a heart rate — unknown, and said.
    const e = await refusal({ mr: [mha('neither.mha', 1)] });
    expect(e.problem).toMatch(
      /^no heart rate in the MR's files \(the 4th ElementSpacing \(1\) has no unit/,
    );
  }, 60_000);
});

describe('a DICOM cine: HeartRate, else NominalInterval, else its trigger times', () => {
  /** 2 slices × `phases` classic files, the given timing tags on each. */
  function cine(name: string, phases: number, tags: (k: number) => object): string {
    const folder = join(dir, name);
    mkdirSync(folder);
    for (let z = 0; z < 2; z++)
      for (let k = 0; k < phases; k++)
        writeDicomSlice(join(folder, `IM-${z}-${k}.dcm`), {
          rows: 6,
          columns: 5,
          position: [0, 0, 7 * z],
          sliceThickness: 7,
          instance: z * phases + k + 1,
          pixels: Uint16Array.from(
            { length: 30 },
            (_, i) => 100 + ((i * 7 + 31 * k + 57 * z) % 300),
          ),
          ...tags(k),
        });
    return folder;
  }

  it('NominalInterval (the R-R in ms) without HeartRate; the first trigger delay kept', async () => {
    const folder = cine('nominal', 4, (k) => ({
      triggerTimeMs: 12 + 200 * k,
      nominalIntervalMs: 800,
    }));
    const { m, warnings } = await imported({ mr: [folder] });
    expect(m.heartRateBpm).toBe(75);
    expect(warnings).not.toMatch(/heart rate/);
    m.modalities.mr!.phaseTimes.forEach((t, k) =>
      expect(Math.abs(t - (12 + 200 * k) / 800)).toBeLessThan(1e-6),
    );
  }, 60_000);

  it('HeartRate first; the trigger delay kept (17.6 ms at 80 bpm)', async () => {
    const folder = cine('rate', 4, (k) => ({
      triggerTimeMs: 17.6 + 187.5 * k,
      heartRateBpm: 80,
      nominalIntervalMs: 700,
    }));
    const { m } = await imported({ mr: [folder] });
    expect(m.heartRateBpm).toBe(80);
    m.modalities.mr!.phaseTimes.forEach((t, k) =>
      expect(Math.abs(t - (17.6 + 187.5 * k) / 750)).toBeLessThan(1e-6),
    );
  }, 60_000);

  it('only trigger times, evenly spaced: the rate estimated from them, and said', async () => {
    const folder = cine('trigger', 5, (k) => ({ triggerTimeMs: 17.6 + 150 * k }));
    const { m, warnings } = await imported({ mr: [folder] });
    // R-R ≈ 5 phases × 150 ms = 750 ms: 80 bpm.
    expect(m.heartRateBpm).toBe(80);
    expect(warnings).toMatch(
      /estimated from the trigger times, 5 phases 150 ms apart \(R-R ≈ 750 ms, 80 bpm\)/,
    );
    m.modalities.mr!.phaseTimes.forEach((t, k) =>
      expect(Math.abs(t - (17.6 + 150 * k) / 750)).toBeLessThan(1e-6),
    );
  }, 60_000);

  it('no rate, no interval, trigger times not evenly spaced: refused for want of the rate', async () => {
    const folder = cine('none', 4, (k) => ({ triggerTimeMs: [0, 100, 150, 400][k] }));
    const e = await refusal({ mr: [folder] });
    expect(e.step).toBe('read MR');
    expect(e.problem).toMatch(/^no heart rate in the MR's files \(no HeartRate \(0018,1088\)/);
    expect(e.need).toBe('heartRate');
    const { m } = await imported({ mr: [folder], heartRateBpm: 60 });
    expect(m.heartRateBpm).toBe(60);
    // The trigger times as fractions of the given R-R (1000 ms).
    m.modalities.mr!.phaseTimes.forEach((t, k) =>
      expect(t).toBeCloseTo([0, 0.1, 0.15, 0.4][k]!, 6),
    );
  }, 60_000);
});
