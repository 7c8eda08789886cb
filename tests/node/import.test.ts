/**
 * The importer: real files through the real readers (our header checks, then @itk-wasm/image-io)
 * and real registration (@itk-wasm/elastix). Corrupt, truncated, contradictory and oversized
 * files give their clear errors and write nothing; numerically hard inputs fail at a named step
 * instead of returning NaN or a wild transform; the phantom, exported as a scanner would hand it
 * over, comes back registered and segmented within the targets (TRE ≤ 2 mm, Dice ≥ 0.85).
 */
import { existsSync, readFileSync, writeFileSync } from 'node:fs';
import { join } from 'node:path';
import { gzipSync } from 'node:zlib';
import { importDir, reject, small } from '../support/importFixtures.ts';
import { beforeAll, describe, expect, it } from 'vitest';
import { identity } from '../../app/shared/math/mat4.ts';
import { openStudy, verifyStudy } from '../../app/shared/study/reader.ts';
import { dirSource } from '../../preprocess/studyFs.ts';
import {
  diceOfPhase,
  importInputsOf,
  tre,
  type PhantomInputs,
} from '../../preprocess/import/exportPhantom.ts';
import { readImagePath, runImport } from '../../preprocess/import/nodeImport.ts';
import { nodeBackend } from '../../preprocess/import/nodeIo.ts';
import { registerRigid, RIGID_SETTINGS } from '../../preprocess/import/register.ts';
import { writeMeta, writeNifti } from '../../preprocess/import/writeFormats.ts';
import { ImportError, type Volume } from '../../preprocess/import/volume.ts';
import { attached, inspectImage, readImageFile } from '../../preprocess/import/formats.ts';
import { memoryFiles } from '../../preprocess/import/io.ts';
import { median3 } from '../../preprocess/import/filters.ts';
import { bsplineTransform, resampleThrough } from '../../preprocess/import/bspline.ts';
import { multiply } from '../../app/shared/math/mat4.ts';
import { toItk } from '../../preprocess/import/volume.ts';
import { nodeFile } from '../../preprocess/import/nodeIo.ts';

const { dir, niftiWith, phantomInputs } = importDir();

describe('readers refuse bad files with the file and the field', () => {
  it('read valid NIfTI (3D, 4D, gzip) and MetaImage back with their geometry', async () => {
    const v = small();
    writeNifti(join(dir, 'four.nii.gz'), [v, { ...v, data: v.data.map((x) => 2 * x) }]);
    const four = await readImagePath(join(dir, 'four.nii.gz'));
    expect(four).toHaveLength(2);
    expect(four[1]!.data[5]).toBe(10);
    expect(four[0]!.voxelToWorld.map((x) => Math.round(x * 1e4) / 1e4)).toEqual(v.voxelToWorld);
    writeMeta(join(dir, 'v.mha'), v);
    expect((await readImagePath(join(dir, 'v.mha')))[0]!.dims).toEqual([6, 5, 4]);
  });
  it('truncated, garbage, damaged gzip, unknown format, missing', async () => {
    await reject(
      niftiWith('trunc', () => undefined, 100),
      /declares 480 bytes.*holds 380 \(truncated\)/,
    );
    writeFileSync(join(dir, 'garbage.nii'), Buffer.alloc(400, 7));
    await reject(join(dir, 'garbage.nii'), /garbage\.nii.*sizeof_hdr/);
    const gz = gzipSync(readFileSync(niftiWith('forgz', () => undefined)));
    writeFileSync(
      join(dir, 'damaged.nii.gz'),
      Buffer.concat([gz.subarray(0, 200), Buffer.alloc(50, 1)]),
    );
    await reject(join(dir, 'damaged.nii.gz'), /damaged\.nii\.gz/);
    writeFileSync(join(dir, 'x.png'), 'x');
    await reject(join(dir, 'x.png'), /unknown format/);
    await reject(join(dir, 'absent.nii'), /absent\.nii.*not found/);
  });
  it('contradictory, oversized, zero spacing, singular orientation', async () => {
    await reject(
      niftiWith('contra', (h) => h.writeFloatLE(3, 80)), // pixdim[1] 3 mm, sform says 1.5
      /contra\.nii.*sform column 1 has scale 1\.5000 mm but pixdim\[1\] is 3 mm \(contradictory/,
    );
    await reject(
      niftiWith('huge', (h) => h.writeInt16LE(4000, 42)),
      /dimension 0 is 4000, over the 2048/,
    );
    await reject(
      niftiWith('neg', (h) => h.writeInt16LE(-3, 44)),
      /sizes must be positive/,
    );
    await reject(
      niftiWith('zero', (h) => {
        h.writeFloatLE(0, 84);
        h.writeInt16LE(0, 254); // no sform: pixdim is the geometry
      }),
      /spacing 1 is 0: finite and positive/,
    );
    await reject(
      niftiWith('singular', (h) => {
        for (const o of [280, 296, 312]) h.writeFloatLE(0, o + 8); // third column all zero
        h.writeFloatLE(0, 88);
      }),
      /singular|spacing 2/,
    );
    const mha = (name: string, header: string) => {
      writeFileSync(join(dir, name), header + 'x'.repeat(10));
      return join(dir, name);
    };
    await reject(
      mha(
        'escape.mhd',
        'NDims = 3\nDimSize = 2 2 2\nElementType = MET_UCHAR\nElementDataFile = ../../etc/passwd\n',
      ),
      /outside the header's folder/,
    );
    await reject(
      mha(
        'short.mha',
        'NDims = 3\nDimSize = 20 20 20\nElementSpacing = 1 1 1\nElementType = MET_UCHAR\nElementDataFile = LOCAL\n',
      ),
      /declares 8000 bytes.*holds 10 \(truncated\)/,
    );
    await reject(
      mha(
        'nanspacing.mha',
        'NDims = 3\nDimSize = 2 2 2\nElementSpacing = 1 nan 1\nElementType = MET_UCHAR\nElementDataFile = LOCAL\n',
      ),
      /ElementSpacing must hold 3 numbers|spacing 1/,
    );
    writeFileSync(
      join(dir, 'bad.nrrd'),
      'NRRD0004\ntype: uchar\ndimension: 3\nsizes: 2 2\nencoding: raw\n\nxxxxxxxx',
    );
    await reject(join(dir, 'bad.nrrd'), /sizes must hold 3 numbers/);
  });
  it('detached headers (.mhd, .nhdr) read the same attached, as the browser worker reads them', async () => {
    const raw = Uint8Array.from({ length: 120 }, (_, i) => (i * 7) % 251);
    writeFileSync(join(dir, 'det.raw'), raw);
    writeFileSync(
      join(dir, 'det.mhd'),
      'ObjectType = Image\nNDims = 3\nDimSize = 6 5 4\nElementSpacing = 1.5 2 2.5\nOffset = -4 -5 -5\nElementType = MET_UCHAR\nElementDataFile = det.raw\n',
    );
    writeFileSync(
      join(dir, 'det.nhdr'),
      'NRRD0004\ntype: uchar\ndimension: 3\nsizes: 6 5 4\nspace: left-posterior-superior\nspace directions: (1.5,0,0) (0,2,0) (0,0,2.5)\nspace origin: (-4,-5,-5)\nencoding: raw\ndata file: det.raw\n\n',
    );
    for (const name of ['det.mhd', 'det.nhdr']) {
      const file = await nodeFile(join(dir, name));
      const direct = (await readImagePath(join(dir, name)))[0]!;
      const one = attached(file, await inspectImage(file));
      expect(one.name).toBe(name.endsWith('.mhd') ? 'det.mha' : 'det.nrrd');
      const copy = join(dir, `attached-${one.name}`);
      writeFileSync(copy, new Uint8Array(await one.blob.arrayBuffer()));
      const back = (await readImagePath(copy))[0]!;
      expect(back.dims).toEqual([6, 5, 4]);
      expect(Array.from(back.data)).toEqual(Array.from(raw));
      expect(back.voxelToWorld).toEqual(direct.voxelToWorld);
    }
    // In memory (the worker's picked files): the data file is found by name, never outside.
    const blob = (b: Uint8Array | string) => new Blob([b as BlobPart]);
    const hdr = readFileSync(join(dir, 'det.mhd'), 'latin1');
    const [mhd] = memoryFiles([
      { name: 'det.mhd', blob: blob(hdr) },
      { name: 'det.raw', blob: blob(raw) },
    ]);
    expect((await inspectImage(mhd!)).detached?.data.name).toBe('det.raw');
    const [alone] = memoryFiles([{ name: 'det.mhd', blob: blob(hdr) }]);
    await expect(readImageFile(alone!, nodeBackend)).rejects.toThrow(
      /det\.mhd.*data file det\.raw not found beside the header/,
    );
    const [esc] = memoryFiles([
      { name: 'e.mhd', blob: blob(hdr.replace('det.raw', '../det.raw')) },
    ]);
    await expect(inspectImage(esc!)).rejects.toThrow(/outside the header's folder/);
  });
  it('non-finite voxels are refused', async () => {
    const v = small();
    v.data[7] = NaN;
    // (ITK's NIfTI reader turns NaN into 0 itself; MetaImage passes it through to our check.)
    writeMeta(join(dir, 'nan.mha'), v, 'float32');
    await reject(join(dir, 'nan.mha'), /nan\.mha.*voxel 7 is not finite/);
  });
});

describe('filters', () => {
  it('the sliding-histogram median of 8-bit data equals the sorted-window median', () => {
    let seed = 7;
    const rnd = () => ((seed = (seed * 16807) % 2147483647) % 256) | 0;
    for (const dims of [
      [7, 6, 5],
      [1, 4, 3],
      [9, 1, 1],
      [23, 17, 11],
    ] as [number, number, number][]) {
      const n = dims[0] * dims[1] * dims[2];
      // Runs of black (outside the cone) between speckle, so the median moves both ways.
      const data = Float32Array.from({ length: n }, (_, i) => (i % 29 < 11 ? 0 : rnd()));
      const v: Volume = { ...small(), dims, data };
      const fast = median3(v).data; // integers 0–255: the histogram path
      const sorted = median3({ ...v, data: v.data.map((x) => x + 0.5) }).data; // the sort path
      expect(Array.from(fast)).toEqual(Array.from(sorted, (x) => x - 0.5));
    }
  });
});

describe('the phantom through the importer', () => {
  let inputs: PhantomInputs;
  const out = join(dir, 'phantom-out');
  let report: Awaited<ReturnType<typeof runImport>>;
  const steps: string[] = [];
  beforeAll(async () => {
    inputs = await phantomInputs();
    report = await runImport({
      ...importInputsOf(inputs),
      out,
      onProgress: (p) => steps.at(-1) !== p.step && steps.push(p.step),
    });
  }, 240_000);

  it('registers the ultrasound to the MR within 2 mm at the landmarks, every phase', () => {
    expect(report.usToMr).toHaveLength(3);
    for (const m of report.usToMr) {
      const e = tre(m, inputs.truth);
      expect(e.mean).toBeLessThan(2);
      expect(e.max).toBeLessThan(3.5);
    }
    expect(tre(identity(), inputs.truth).mean).toBeGreaterThan(5); // the misregistration is real
  });

  it('propagates the end-diastolic labels to every phase with Dice ≥ 0.85', async () => {
    const study = await openStudy(dirSource(out));
    const d = await Promise.all([0, 1, 2, 3].map((k) => diceOfPhase(study, inputs, k)));
    expect(Math.min(...d.flat())).toBeGreaterThanOrEqual(0.85);
  });

  it('our B-spline evaluation resamples as transformix does (oblique grid), all labels in one pass', async () => {
    const mr = await readImagePath(inputs.mr[0]!);
    const [a, b] = [0.4, 0.25];
    const [ca, sa, cb, sb] = [Math.cos(a), Math.sin(a), Math.cos(b), Math.sin(b)];
    const R = multiply(
      [1, 0, 0, 0, 0, ca, -sa, 0, 0, sa, ca, 0, 0, 0, 0, 1],
      [cb, 0, sb, 0, 0, 1, 0, 0, -sb, 0, cb, 0, 0, 0, 0, 1],
    );
    const oblique = (v: Volume): Volume => ({ ...v, voxelToWorld: multiply(R, v.voxelToWorld) });
    const [fixed, moving] = [oblique(mr[2]!), oblique(mr[0]!)];
    const pm = await nodeBackend.defaultParameterMap('bspline', {
      numberOfResolutions: 2,
      finalGridSpacing: 12,
    });
    Object.assign(pm, {
      MaximumNumberOfIterations: ['100'],
      ASGDParameterEstimationMethod: ['DisplacementDistribution'],
      WriteResultImage: ['false'],
    });
    const tp = structuredClone(await nodeBackend.elastix([pm], toItk(fixed), toItk(moving)));
    for (const m of tp) {
      m.ResampleInterpolator = ['FinalLinearInterpolator'];
      m.DefaultPixelValue = ['0'];
    }
    const coef = tp[0]!.TransformParameters!.map((x) => Math.abs(Number(x)));
    expect(Math.max(...coef)).toBeGreaterThan(2); // a real deformation, not the identity
    const ref = (await nodeBackend.transformix(toItk(moving), tp)).data as Float32Array;
    const t = bsplineTransform(tp);
    const ours = resampleThrough(t, moving, fixed)[0]!;
    let worst = 0;
    for (let i = 0; i < ref.length; i++) worst = Math.max(worst, Math.abs(ref[i]! - ours[i]!));
    expect(worst).toBeLessThan(1e-3); // intensities 0–255
    // Labels 1–3 in one pass equal each binary mask resampled alone.
    const labels = { ...moving, data: (await readImagePath(inputs.labels!))[0]!.data };
    const joint = resampleThrough(t, labels, fixed, 3);
    for (const s of [1, 2, 3]) {
      const alone = resampleThrough(
        t,
        { ...labels, data: labels.data.map((x) => +(x === s)) },
        fixed,
      )[0]!;
      let d = 0;
      for (let i = 0; i < alone.length; i++)
        d = Math.max(d, Math.abs(alone[i]! - joint[s - 1]![i]!));
      expect(d).toBeLessThan(1e-6);
    }
  });

  it('writes a valid package with the registration and progress through every step', async () => {
    const m = await verifyStudy(dirSource(out));
    expect(m.registration?.method).toBe('elastix-mattes-mi-rigid');
    expect(m.registration?.usToMr).toHaveLength(3);
    expect(m.channels.map((c) => c.id)).toEqual(['mr', 'laa', 'myo', 'rav', 'us']);
    expect(m.heartRateBpm).toBe(inputs.heartRateBpm);
    expect(steps).toEqual([
      'read MR',
      'read ultrasound',
      'read labels',
      'quantize',
      'register ultrasound',
      'propagate segmentation',
      'write package',
      'done',
    ]);
  });

  it('hard inputs fail at a named step, never NaN or a wild transform; nothing is written', async () => {
    const mr = (await readImagePath(inputs.mr[0]!))[0]!;
    const us = (await readImagePath(inputs.us[0]!))[0]!;
    const setting = RIGID_SETTINGS.find((s) => s.name === 'quick')!;
    const fails = async (v: Volume, init: number[], re: RegExp) => {
      const e = await registerRigid(nodeBackend, v, mr, init, setting).catch((x: unknown) => x);
      expect(e).toBeInstanceOf(ImportError);
      expect((e as ImportError).step).toBe('register ultrasound to MR');
      expect((e as Error).message).toMatch(re);
    };
    await fails(
      { ...us, data: new Float32Array(us.data.length).fill(180) },
      identity(),
      /constant/,
    );
    await fails({ ...us, data: new Float32Array(us.data.length) }, identity(), /constant/);
    await fails(
      us,
      [1, 0, 0, 600, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1],
      /do not overlap after initialisation \(0 %/,
    );
    const thin: Volume = {
      ...us,
      dims: [us.dims[0], us.dims[1], 1],
      data: us.data.subarray(0, us.dims[0] * us.dims[1]),
    };
    await fails(thin, identity(), /1 voxel\(s\) thick along axis 2/);
    // Through the importer: an empty ultrasound names its step, and --out stays untouched.
    const empty = join(dir, 'empty-us.mha');
    writeMeta(empty, { ...us, data: new Float32Array(us.data.length) });
    const bad = join(dir, 'not-written');
    const e = await runImport({ mr: inputs.mr, us: [empty], out: bad }).catch((x: unknown) => x);
    expect((e as ImportError).step).toBe('register ultrasound to MR');
    expect((e as Error).message).toMatch(/ultrasound phase 0.*empty or constant/);
    expect(existsSync(bad)).toBe(false);
  }, 120_000);

  it('extreme intensity ranges register as well as 8-bit ones (robust windowing)', async () => {
    const us = (await readImagePath(inputs.us[0]!))[0]!;
    const huge = join(dir, 'huge-us.mha');
    writeMeta(huge, { ...us, data: Float32Array.from(us.data, (x) => x * 1e30 - 5e31) }, 'float32');
    const r = await runImport({ mr: inputs.mr, us: [huge], out: join(dir, 'huge-out') });
    expect(r.usToMr[0]!.every(Number.isFinite)).toBe(true);
    expect(tre(r.usToMr[0]!, inputs.truth).mean).toBeLessThan(2);
  }, 120_000);
});
