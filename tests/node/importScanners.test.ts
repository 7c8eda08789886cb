/**
 * The importer on files as real scanners and PACS hand them over (issue: real scanners' data):
 * geometry that is true or refused (a sheared sform, non-time intents, a contradictory header
 * and the choice that resolves it, NaN voxels, no orientation), DICOM folders with stray files,
 * several series, rates that differ by slice, one slice, and the whole import's memory budget. Real files (NIfTI and DICOM written here) through the
 * real readers (@itk-wasm/image-io, @itk-wasm/dicom).
 */
import { existsSync, mkdirSync, writeFileSync } from 'node:fs';
import { join } from 'node:path';
import { importDir, reject, small } from '../support/importFixtures.ts';
import { describe, expect, it } from 'vitest';
import { openStudy } from '../../app/shared/study/reader.ts';
import { dirSource } from '../../preprocess/studyFs.ts';
import { readImagePath, runImport } from '../../preprocess/import/nodeImport.ts';
import { nodeBackend, nodeFile } from '../../preprocess/import/nodeIo.ts';
import { writeNifti } from '../../preprocess/import/writeFormats.ts';
import { readImageFile } from '../../preprocess/import/formats.ts';
import { writeDicomSlice } from '../support/dicomWriter.ts';

const { dir, niftiWith } = importDir();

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
  const out = (name: string) => join(dir, `${name}-study`);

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
      /the inputs need about .* GiB to import, over the 0\.0 GiB budget/,
    );
    expect(steps).toEqual([]);
    // A DICOM series: refused once its tags say its size, before its pixels are read.
    const d = await runImport({
      mr: [cine('budget-dcm')],
      out: out('budget-dcm'),
      memoryBudgetBytes: 1000,
    }).catch((x: unknown) => x);
    expect((d as Error).message).toMatch(/over the 0\.0 GiB budget/);
    expect(existsSync(out('budget-dcm'))).toBe(false);
  });
});
