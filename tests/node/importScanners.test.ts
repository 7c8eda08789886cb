/**
 * The importer on files as real scanners and PACS hand them over (issue: real scanners' data):
 * geometry that is true or refused (a sheared sform, non-time intents, a contradictory header
 * and the choice that resolves it — for the MR, its label map and the ultrasound, issue 34 part
 * 2 —, NaN voxels, no orientation), DICOM folders with stray files, files without the preamble,
 * several series, rates that differ by slice, one slice, and the whole import's memory budget
 * (every input, a DICOM MR's too: issue 34 part 5). Real files (NIfTI and DICOM written here)
 * through the real readers (@itk-wasm/image-io, @itk-wasm/dicom).
 */
import { existsSync, mkdirSync, readFileSync, writeFileSync } from 'node:fs';
import { join } from 'node:path';
import { gzipSync } from 'node:zlib';
import { importDir, reject, small } from '../support/importFixtures.ts';
import { describe, expect, it } from 'vitest';
import { openStudy } from '../../app/shared/study/reader.ts';
import { dirSource } from '../../preprocess/studyFs.ts';
import { readImagePath, runImport } from '../../preprocess/import/nodeImport.ts';
import { nodeBackend, nodeFile } from '../../preprocess/import/nodeIo.ts';
import { writeNifti } from '../../preprocess/import/writeFormats.ts';
import { GEOMETRY_SOURCES, readImageFile } from '../../preprocess/import/formats.ts';
import { SMALL_PHANTOM, tre } from '../../preprocess/import/exportPhantom.ts';
import type { Volume } from '../../preprocess/import/volume.ts';
import { writeDicomSlice } from '../support/dicomWriter.ts';
import { writeStudyCine } from '../support/studyCine.ts';
import { memoryPhantom } from '../support/smallPhantom.ts';
import { runCli } from '../support/cli.ts';

const { dir, niftiWith, phantomInputs } = importDir();
const out = (name: string) => join(dir, `${name}-study`);
const fails = (p: Promise<unknown>) =>
  p.then(
    () => new Error('imported'),
    (e: unknown) => e as Error,
  );

describe('geometry that is true or refused', () => {
  it('geometry that is true or refused: a sheared sform, vector intents, a two-file NIfTI, no orientation', async () => {
    // An 18.5° shear between the i and k axes (a gantry tilt), scales still matching pixdim.
    const tilt = (18.5 * Math.PI) / 180;
    await reject(
      niftiWith('sheared', (h) => {
        h.writeFloatLE(2.5 * Math.sin(tilt), 280 + 8); // srow_x[2]
        h.writeFloatLE(2.5 * Math.cos(tilt), 312 + 8); // srow_z[2]
      }),
      /sheared\.nii.*the sform is sheared: its i and k axes are 18\.5° from perpendicular \(a gantry tilt\)/,
    );
    await reject(
      niftiWith('rgb', (h) => h.writeInt16LE(2003, 68)), // intent RGB_VECTOR
      /intent RGB_VECTOR \(2003\): its extra dimension holds components, not cardiac phases/,
    );
    await reject(
      niftiWith('vec5', (h) => {
        h.writeInt16LE(5, 40);
        h.writeInt16LE(1, 48);
        h.writeInt16LE(3, 50);
      }),
      /dim\[5\] is 3: a 5th dimension holds vector components/,
    );
    // A label map may say it is one; an image may not.
    const labelIntent = niftiWith('labelintent', (h) => h.writeInt16LE(1002, 68));
    await reject(labelIntent, /intent LABEL/);
    const asLabels = await readImageFile(await nodeFile(labelIntent), nodeBackend, {
      purpose: 'labels',
    });
    expect(asLabels).toHaveLength(1);
    writeFileSync(join(dir, 'two.hdr'), Buffer.alloc(348));
    await reject(
      join(dir, 'two.hdr'),
      /two-file NIfTI \(\.hdr \+ \.img\) is not read: make it one \.nii/,
    );
    const warnings: string[] = [];
    const bare = niftiWith('bare', (h) => h.writeInt16LE(0, 254)); // no sform, no qform
    await readImageFile(await nodeFile(bare), nodeBackend, { warnings });
    expect(warnings.join(' ')).toMatch(
      /bare\.nii: no orientation \(qform_code and sform_code are 0\)/,
    );
  });

  it('a contradictory header (sform scale against pixdim) offers a choice, and the choice holds', async () => {
    const contra = niftiWith('contra2', (h) => h.writeFloatLE(3, 80)); // pixdim[1] 3 mm, sform 1.5
    await reject(
      contra,
      /contradictory header\): say which to trust — --geometry sform \(its 1\.500 mm\) or --geometry pixdim \(pixdim's 3 mm along the sform's axes\)/,
    );
    const read = async (geometry: 'sform' | 'pixdim') =>
      (await readImageFile(await nodeFile(contra), nodeBackend, { geometry }))[0]!;
    const s = await read('sform');
    expect(s.spacing[0]).toBeCloseTo(1.5, 5);
    const p = await read('pixdim');
    expect(p.spacing[0]).toBeCloseTo(3, 5);
    // The same world origin and axes either way; only the scale along i differs.
    expect(p.voxelToWorld[3]).toBeCloseTo(s.voxelToWorld[3]!, 4);
    expect(p.voxelToWorld[0]! / s.voxelToWorld[0]!).toBeCloseTo(2, 5);
    // As the reader places the file when nothing contradicts: the sform, in LPS.
    const plain = (await readImagePath(niftiWith('plain', () => undefined)))[0]!;
    expect(s.voxelToWorld.map((v) => +v.toFixed(4))).toEqual(
      plain.voxelToWorld.map((v) => +v.toFixed(4)),
    );
    await expect(
      readImageFile(await nodeFile(contra), nodeBackend, { geometry: 'qform' }),
    ).rejects.toThrow(/--geometry qform: this file has no qform/);
  });

  /**
   * `v` as an ACDC-like frame file (.nii.gz): pixdim 1.5625 × 1.5625 × 10 mm, an sform whose
   * scale (1.4 × 1.4 × 9 mm) contradicts it, and a qform with pixdim turned 90° about z.
   */
  function acdcLike(name: string, v: Volume, type: 'float32' | 'uint8'): string {
    const raw = join(dir, `${name}-raw.nii`);
    writeNifti(raw, [v], type);
    const h = readFileSync(raw);
    [1.5625, 1.5625, 10].forEach((p, i) => h.writeFloatLE(p, 80 + 4 * i)); // pixdim[1..3]
    h.writeInt16LE(1, 252); // qform_code: scanner
    h.writeInt16LE(1, 254); // sform_code: scanner
    [0, 0, Math.SQRT1_2].forEach((q, i) => h.writeFloatLE(q, 256 + 4 * i)); // quatern_b, c, d
    [5, 6, 7].forEach((o, i) => h.writeFloatLE(o, 268 + 4 * i)); // qoffset_x, y, z
    const srow = [
      [1.4, 0, 0, 10],
      [0, 1.4, 0, -20],
      [0, 0, 9, 30],
    ];
    srow.forEach((r, i) => r.forEach((x, c) => h.writeFloatLE(x, 280 + 16 * i + 4 * c)));
    const file = join(dir, `${name}.nii.gz`);
    writeFileSync(file, gzipSync(h));
    return file;
  }

  it('an ACDC-like frame and its label map (sform against pixdim) import with each --geometry choice', async () => {
    // Each choice's voxel → world in LPS (NIfTI's RAS with x and y negated), by hand: the sform;
    // the sform's axes at pixdim's spacing; the qform (R = 90° about z, pixdim, its offsets).
    const want: Record<(typeof GEOMETRY_SOURCES)[number], number[]> = {
      sform: [-1.4, 0, 0, -10, 0, -1.4, 0, 20, 0, 0, 9, 30, 0, 0, 0, 1],
      pixdim: [-1.5625, 0, 0, -10, 0, -1.5625, 0, 20, 0, 0, 10, 30, 0, 0, 0, 1],
      qform: [0, 1.5625, 0, -5, -1.5625, 0, 0, -6, 0, 0, 10, 7, 0, 0, 0, 1],
    };
    // ACDC keeps each frame and its label map (_gt) under one header.
    const frame = acdcLike('patient001_frame01', small(), 'float32');
    const labels = small(Float32Array.from({ length: 120 }, (_, i) => i % 4));
    const gt = acdcLike('patient001_frame01_gt', labels, 'uint8');
    const e = await fails(runImport({ mr: [frame], labels: gt, out: out('acdc') }));
    expect(e.message).toMatch(
      /^read \(patient001_frame01\.nii\.gz\): sform column 1 has scale 1\.4000 mm but pixdim\[1\] is 1\.5625 mm \(contradictory header\): say which to trust — --geometry sform .*, --geometry qform .* or --geometry pixdim/,
    );
    expect(existsSync(out('acdc'))).toBe(false);
    for (const geometry of GEOMETRY_SOURCES) {
      const r = await runImport({
        mr: [frame],
        labels: gt,
        geometry,
        heartRateBpm: 60, // one 3D frame carries no rate: the user's
        out: out(`acdc-${geometry}`),
      });
      const study = await openStudy(dirSource(out(`acdc-${geometry}`)));
      const m = study.manifest;
      m.grids.mr!.voxelToWorld.forEach((x, i) =>
        expect(x, geometry).toBeCloseTo(want[geometry][i]!, 5),
      );
      // The label map was read on the same choice (else refused, or off the MR's grid).
      expect(m.channels.filter((c) => c.kind === 'mask')).toHaveLength(3);
      for (const f of ['patient001_frame01.nii.gz', 'patient001_frame01_gt.nii.gz'])
        expect(r.warnings.join('\n')).toContain(`${f}: geometry from the ${geometry} (--geometry)`);
    }
  });

  it('the ultrasound is read with the choice too, and registers on its chosen grid', async () => {
    const inputs = await phantomInputs();
    // Phase 0 of the phantom's ultrasound as a NIfTI whose pixdim[1] is twice its sform's scale:
    // the sform is the true grid.
    const [us] = await readImagePath(inputs.us[0]!);
    const file = join(dir, 'us-contra.nii');
    writeNifti(file, [us!], 'uint8');
    const h = readFileSync(file);
    h.writeFloatLE(2 * us!.spacing[0], 80);
    writeFileSync(file, h);
    const o = { mr: inputs.mr, us: [file], usTimes: [0], heartRateBpm: inputs.heartRateBpm };
    const steps: string[] = [];
    const e = await fails(
      runImport({ ...o, out: out('us-contra'), onProgress: (p) => steps.push(p.step) }),
    );
    expect(e.message).toMatch(
      /^read \(us-contra\.nii\): .*contradictory header\): say which to trust/,
    );
    expect(steps).toEqual([]); // refused from the headers, before the MR is read
    const r = await runImport({ ...o, geometry: 'sform', out: out('us-sform') });
    const m = (await openStudy(dirSource(out('us-sform')))).manifest;
    m.grids.us!.voxelToWorld.forEach((x, i) => expect(x).toBeCloseTo(us!.voxelToWorld[i]!, 4));
    expect(tre(r.usToMr[0]!, inputs.truth).mean).toBeLessThan(2);
  });

  it('NaN voxels in a NIfTI are counted and refused (the reader would make them 0)', async () => {
    const v = small();
    for (const i of [7, 8, 100]) v.data[i] = NaN;
    writeNifti(join(dir, 'nan.nii'), [v, small()]);
    await reject(
      join(dir, 'nan.nii'),
      /nan\.nii.*3 of 240 voxels are NaN \(the first is voxel 7\)/,
    );
    writeNifti(join(dir, 'nan.nii.gz'), [small(), v]);
    await reject(join(dir, 'nan.nii.gz'), /3 of 240 voxels are NaN \(the first is voxel 127\)/);
  });
});

describe('DICOM folders as scanners and PACS hand them over', () => {
  /** A cine series: `slices` × `phases` files of 8×8 pixels, 6 mm apart, in a new folder. */
  function cine(
    name: string,
    o: {
      slices?: number;
      phases?: number;
      rates?: number[];
      series?: number;
      thickness?: number;
    } = {},
  ): string {
    const folder = join(dir, name);
    mkdirSync(folder, { recursive: true });
    const slices = o.slices ?? 2,
      phases = o.phases ?? 4;
    for (let z = 0; z < slices; z++)
      for (let k = 0; k < phases; k++) {
        const hr = o.rates?.[z] ?? 60;
        const n = (o.series ?? 1) * 1000 + z * phases + k + 1;
        writeDicomSlice(join(folder, `IM-${n}.dcm`), {
          rows: 8,
          columns: 8,
          position: [0, 0, 6 * z],
          sliceThickness: o.thickness ?? 6,
          triggerTimeMs: (k * 60_000) / hr / phases,
          heartRateBpm: hr,
          instance: n,
          seriesUid: `1.2.826.0.1.3680043.9.7777.1.${o.series ?? 1}`,
          seriesNumber: o.series ?? 1,
          pixels: Uint16Array.from({ length: 64 }, (_, i) => 100 + ((i + 7 * k + 13 * z) % 50)),
        });
      }
    return folder;
  }
  it('a stray file is skipped and counted; the series imports', async () => {
    const folder = cine('stray');
    writeFileSync(join(folder, 'README.txt'), 'exported from PACS');
    const r = await runImport({ mr: [folder], out: out('stray') });
    expect(r.mrPhases).toBe(4);
    expect(r.warnings.join(' ')).toMatch(/1 file\(s\) skipped, not DICOM: README\.txt/);
  });

  it('two series in one folder are listed to choose from, and the chosen one imports', async () => {
    const folder = cine('two');
    cine('two', { series: 2, phases: 5, slices: 3 });
    const e = await runImport({ mr: [folder], out: out('two') }).catch((x: unknown) => x);
    expect((e as Error).message).toMatch(
      /2 series in this folder — choose one with --series N .*1: series 1 “cine”, 8 files; 2: series 2 “cine”, 15 files/,
    );
    const r = await runImport({ mr: [folder], out: out('two-2'), series: 2 });
    expect(r.mrPhases).toBe(5);
    const study = await openStudy(dirSource(out('two-2')));
    expect(study.manifest.grids.mr!.dims).toEqual([8, 8, 3]);
  });

  it('heart rate and phase times come from one slice; rates that disagree are said', async () => {
    const r = await runImport({ mr: [cine('rates', { rates: [85, 87] })], out: out('rates') });
    expect(r.warnings.join(' ')).toMatch(
      /HeartRate \(0018,1088\) differs across slices: 85–87 bpm.*first slice's \(85 bpm\)/,
    );
    const m = (await openStudy(dirSource(out('rates')))).manifest;
    expect(m.heartRateBpm).toBe(85);
    // The first slice's trigger times at its own rate: phases evenly a quarter of R-R apart.
    m.modalities.mr!.phaseTimes.forEach((t, k) => expect(t).toBeCloseTo(k / 4, 6));
  });

  it('one slice takes its SliceThickness as the third spacing', async () => {
    const r = await runImport({ mr: [cine('one', { slices: 1, thickness: 8 })], out: out('one') });
    expect(r.warnings.join(' ')).toMatch(/one slice: its SliceThickness \(8 mm\)/);
    const g = (await openStudy(dirSource(out('one')))).manifest.grids.mr!;
    expect(g.spacing[2]).toBeCloseTo(8, 6);
  });

  it('a CT series whose files lack the preamble imports; a folder of no DICOM names its files, with no wasm trace', async () => {
    // As some archives keep them: the meta group first (no 128 bytes, no "DICM"), or the data
    // set alone, explicit VR. Our reader reads both; GDCM is not asked.
    const folder = join(dir, 'ct-bare');
    mkdirSync(folder);
    for (let z = 0; z < 2; z++) {
      const part10 = join(dir, `ct-${z}.dcm`);
      writeDicomSlice(part10, {
        rows: 8,
        columns: 8,
        position: [0, 0, 2 * z],
        sliceThickness: 2,
        instance: z + 1,
        sopClass: '1.2.840.10008.5.1.4.1.1.2', // CT Image Storage
        pixels: Uint16Array.from({ length: 64 }, (_, i) => 1000 + ((i + 9 * z) % 40)),
      });
      const b = readFileSync(part10);
      const metaEnd = 144 + b.readUInt32LE(140);
      writeFileSync(join(folder, `CT${z + 1}`), z ? b.subarray(metaEnd) : b.subarray(132));
    }
    // One static phase carries no heart rate: the user's.
    const r = await runImport({ mr: [folder], heartRateBpm: 60, out: out('ct-bare') });
    expect(r.mrPhases).toBe(1);
    expect((await openStudy(dirSource(out('ct-bare')))).manifest.grids.mr!.dims).toEqual([8, 8, 2]);
    expect(r.warnings.join(' ')).not.toMatch(/skipped/);
    // The command line, as a user sees it: the files named, nothing of itk-wasm's output.
    const junk = join(dir, 'no-dicom');
    mkdirSync(junk);
    writeFileSync(join(junk, 'notes.txt'), 'exported from the archive');
    writeFileSync(join(junk, 'scan.raw'), Buffer.alloc(4096, 7));
    const c = await runCli('preprocess/cli/import.ts', ['--mr', junk, '--out', out('no-dicom')]);
    expect(c.code).toBe(1);
    expect(c.stderr).toMatch(
      /import failed at "read DICOM" in no-dicom: none of its 2 files is a readable DICOM file \(notes\.txt, scan\.raw\)/,
    );
    expect(c.stdout + c.stderr).not.toMatch(/Exception|stderr:|Could not read|Debug mode/);
  });

  it('a DICOM MR with ultrasound is checked whole from its tags, before a pixel is read; under the budget it imports', async () => {
    // The small phantom's MR as the cine a scanner sends (50 slices × 4 phases), one volume of
    // its ultrasound: about 9.8 MiB to import — the MR alone 4.7 MiB (all that was checked),
    // the ultrasound alone 5.1 MiB.
    const inputs = await phantomInputs();
    const cineDir = join(dir, 'budget-cine');
    await writeStudyCine(await openStudy((await memoryPhantom(SMALL_PHANTOM)).source), cineDir, {
      seriesUid: '1.2.826.0.1.3680043.9.7777.1.8',
      seriesNumber: 8,
      frameOfReferenceUid: '1.2.826.0.1.3680043.9.7777.1.0.8',
      patientName: 'BUDGET^TEST',
      patientId: 'B-1',
    });
    const o = { mr: [cineDir], us: [inputs.us[0]!], usTimes: [0] };
    const MiB = 1024 ** 2;
    const refused: [string, number][] = [];
    const e = await fails(
      runImport({
        ...o,
        out: out('budget-whole'),
        memoryBudgetBytes: 8 * MiB,
        onProgress: (p) => refused.push([p.step, p.fraction]),
      }),
    );
    expect(e.message).toMatch(
      /^read: the inputs need about 9\.8 MiB to import, over the 8\.0 MiB budget: crop or subsample/,
    );
    expect(existsSync(out('budget-whole'))).toBe(false);
    const seen: [string, number][] = [];
    const r = await runImport({
      ...o,
      out: out('budget-under'),
      memoryBudgetBytes: 12 * MiB,
      onProgress: (p) => seen.push([p.step, p.fraction]),
    });
    expect([r.mrPhases, r.usPhases]).toEqual([4, 1]);
    expect(tre(r.usToMr[0]!, inputs.truth).mean).toBeLessThan(2);
    // Refused once the tags gave the MR's size: within the listing, the first half of reading
    // the MR (its pixels are the second half), and nothing after it begun.
    const readMr = Math.max(...seen.filter(([s]) => s === 'read MR').map(([, f]) => f));
    expect(new Set(refused.map(([s]) => s))).toEqual(new Set(['read MR']));
    expect(Math.max(...refused.map(([, f]) => f))).toBeLessThanOrEqual(readMr / 2 + 1e-9);
    expect(Math.max(...refused.map(([, f]) => f))).toBeGreaterThan(readMr / 4); // it listed
  });

  it('a memory budget for the whole import is checked from the headers before any voxel is read', async () => {
    const steps: string[] = [];
    writeNifti(join(dir, 'budget.nii.gz'), [small(), small(), small()]);
    const e = await runImport({
      mr: [join(dir, 'budget.nii.gz')],
      out: out('budget'),
      memoryBudgetBytes: 1000,
      onProgress: (p) => steps.push(p.step),
    }).catch((x: unknown) => x);
    expect((e as Error).message).toMatch(
      /the inputs need about .* MiB to import, over the 0\.0 MiB budget/,
    );
    expect(steps).toEqual([]);
    // A DICOM series: refused once its tags say its size, before its pixels are read.
    const d = await runImport({
      mr: [cine('budget-dcm')],
      out: out('budget-dcm'),
      memoryBudgetBytes: 1000,
    }).catch((x: unknown) => x);
    expect((d as Error).message).toMatch(/over the 0\.0 MiB budget/);
    expect(existsSync(out('budget-dcm'))).toBe(false);
  });
});
