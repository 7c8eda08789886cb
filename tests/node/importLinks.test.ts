/**
 * Inputs laid out as symbolic links (issue 34, part 3), as data sets often are (git-annex and
 * DataLad keep each file in a folder of its own behind a link, a download cache names its files
 * by their hash): a folder that is a link, a folder of links, a link that leads nowhere, a
 * detached header and its data in different folders, a file whose real name has no extension.
 * itk-wasm reads by path inside its own file system, where a link leads nowhere: these imported
 * with false reasons ("GDCM cannot read its tags", "image-io could not read it (180800)") while
 * the same files by their real paths imported. The DICOM here is in the deflated syntax, so GDCM
 * (not our own reader) reads its tags and pixels by path; the NIfTI is read by image-io by path.
 * Real files, real readers; the links relative, as git-annex makes them.
 */
import { existsSync, mkdirSync, readFileSync, symlinkSync, writeFileSync } from 'node:fs';
import { join } from 'node:path';
import { beforeAll, describe, expect, it } from 'vitest';
import { expectSamePackage, importDir, small } from '../support/importFixtures.ts';
import { writeDeflated, writeDicomSlice } from '../support/dicomWriter.ts';
import { readImagePath, runImport } from '../../preprocess/import/nodeImport.ts';
import { folderFiles } from '../../preprocess/import/nodeIo.ts';
import { writeMeta, writeNifti } from '../../preprocess/import/writeFormats.ts';

const { dir } = importDir();
const data = join(dir, 'data'); // the real files
const set = join(dir, 'set'); // the layouts of links
const out = (name: string) => join(dir, `${name}-study`);
const fails = (p: Promise<unknown>) =>
  p.then(
    () => new Error('imported'),
    (e: unknown) => e as Error,
  );

/** A 2-slice × 2-phase cine in the deflated syntax, in `data/cine`: its file names. */
function deflatedCine(): string[] {
  mkdirSync(join(data, 'cine'), { recursive: true });
  mkdirSync(join(data, 'plain'), { recursive: true });
  const names: string[] = [];
  for (let z = 0; z < 2; z++)
    for (let k = 0; k < 2; k++) {
      const n = z * 2 + k + 1;
      const plain = join(data, 'plain', `IM-${n}.dcm`);
      writeDicomSlice(plain, {
        rows: 8,
        columns: 8,
        position: [0, 0, 6 * z],
        triggerTimeMs: k * 400,
        heartRateBpm: 75,
        instance: n,
        pixels: Uint16Array.from({ length: 64 }, (_, i) => 100 + ((i + 7 * k + 13 * z) % 50)),
      });
      writeDeflated(plain, join(data, 'cine', `IM-${n}.dcm`));
      names.push(`IM-${n}.dcm`);
    }
  return names;
}
let cine: string[];

describe('inputs behind symbolic links import as the real files do', () => {
  // The packages of the real files, by their real paths: what every layout of links must give.
  beforeAll(async () => {
    cine = deflatedCine();
    // Two frames 0.375 s apart: a cine of 80 bpm (the file's own rate).
    writeNifti(
      join(data, 'mr.nii'),
      [small(), small(Float32Array.from(small().data, (x) => 3 * x))],
      'float32',
      0.375,
    );
    mkdirSync(set, { recursive: true });
    expect((await runImport({ mr: [join(data, 'cine')], out: out('cine-real') })).mrPhases).toBe(2);
    expect((await runImport({ mr: [join(data, 'mr.nii')], out: out('nifti-real') })).mrPhases).toBe(
      2,
    );
  });

  it('a folder that is a link: a DICOM cine, and a NIfTI reached through it', async () => {
    symlinkSync('../data/cine', join(set, 'cine'));
    symlinkSync('../data', join(set, 'data'));
    await runImport({ mr: [join(set, 'cine')], out: out('cine-linked') });
    expectSamePackage(out('cine-real'), out('cine-linked'));
    await runImport({ mr: [join(set, 'data', 'mr.nii')], out: out('nifti-via-folder') });
    expectSamePackage(out('nifti-real'), out('nifti-via-folder'));
  });

  it('a folder of links (each file elsewhere): the DICOM files of a cine, a NIfTI MR', async () => {
    mkdirSync(join(set, 'files'));
    for (const f of cine) symlinkSync(`../../data/cine/${f}`, join(set, 'files', f));
    const files = await folderFiles(join(set, 'files'));
    // Named as the folder names them, read where they are.
    expect(files.map((f) => f.name)).toEqual(cine);
    expect(files.map((f) => f.path)).toEqual(cine.map((f) => join(data, 'cine', f)));
    await runImport({ mr: [join(set, 'files')], out: out('files-linked') });
    expectSamePackage(out('cine-real'), out('files-linked'));
    symlinkSync('../data/mr.nii', join(set, 'mr.nii'));
    await runImport({ mr: [join(set, 'mr.nii')], out: out('nifti-linked') });
    expectSamePackage(out('nifti-real'), out('nifti-linked'));
  });

  it('a link that leads nowhere is refused by its path and its target; a missing path by its path', async () => {
    // A DataLad data set whose last file was never fetched: the folder is refused whole.
    mkdirSync(join(set, 'partial'));
    for (const f of cine.slice(0, 3)) symlinkSync(`../../data/cine/${f}`, join(set, 'partial', f));
    symlinkSync('../../data/cine/IM-9.dcm', join(set, 'partial', 'IM-4.dcm'));
    const d = await fails(runImport({ mr: [join(set, 'partial')], out: out('partial') }));
    expect(d.message).toBe(
      `read (IM-4.dcm): a dangling symbolic link: ${join(set, 'partial', 'IM-4.dcm')} points to ${join(data, 'cine', 'IM-9.dcm')}, which does not exist`,
    );
    expect(existsSync(out('partial'))).toBe(false);
    symlinkSync('../data/gone.nii', join(set, 'gone.nii'));
    const n = await fails(runImport({ mr: [join(set, 'gone.nii')], out: out('gone') }));
    expect(n.message).toBe(
      `read (gone.nii): a dangling symbolic link: ${join(set, 'gone.nii')} points to ${join(data, 'gone.nii')}, which does not exist`,
    );
    expect(existsSync(out('gone'))).toBe(false);
    const m = await fails(runImport({ mr: [join(set, 'nope', 'mr.nii')], out: out('nope') }));
    expect(m.message).toBe(`read (mr.nii): file not found: ${join(set, 'nope', 'mr.nii')}`);
    const f = await fails(folderFiles(join(set, 'nope')));
    expect(f.message).toBe(`read DICOM (nope): folder not found: ${join(set, 'nope')}`);
  });

  it('a detached header and its data as links into folders of their own, a file named by its hash', async () => {
    // git-annex: each file's content in a folder of its own; the header names its data beside it.
    const v = small();
    mkdirSync(join(data, 'annex', 'a'), { recursive: true });
    mkdirSync(join(data, 'annex', 'b'));
    writeMeta(join(data, 'whole.mha'), v, 'float32');
    const whole = readFileSync(join(data, 'whole.mha'));
    const at = whole.indexOf('ElementDataFile = LOCAL\n');
    const header = whole.subarray(0, at).toString('latin1') + 'ElementDataFile = mr.raw\n';
    writeFileSync(join(data, 'annex', 'a', 'KEY-mhd'), header);
    writeFileSync(join(data, 'annex', 'b', 'KEY-raw'), whole.subarray(at + 24));
    mkdirSync(join(set, 'annexed'));
    symlinkSync('../../data/annex/a/KEY-mhd', join(set, 'annexed', 'mr.mhd'));
    symlinkSync('../../data/annex/b/KEY-raw', join(set, 'annexed', 'mr.raw'));
    const [read] = await readImagePath(join(set, 'annexed', 'mr.mhd'));
    expect(Array.from(read!.data)).toEqual(Array.from(v.data));
    expect(read!.voxelToWorld).toEqual(v.voxelToWorld);
    // A download cache: `mr.nii` a link to a blob named by its hash, no extension.
    mkdirSync(join(data, 'blobs'));
    writeFileSync(join(data, 'blobs', '9f86d081884c7d65'), readFileSync(join(data, 'mr.nii')));
    symlinkSync('../data/blobs/9f86d081884c7d65', join(set, 'cached.nii'));
    await runImport({ mr: [join(set, 'cached.nii')], out: out('nifti-cached') });
    expectSamePackage(out('nifti-real'), out('nifti-cached'));
  });
});
