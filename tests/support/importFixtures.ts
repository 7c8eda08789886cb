/**
 * The importer tests' small files: a 6×5×4 oblique-free volume, a valid NIfTI with a patched
 * header, the small phantom exported as a scanner would hand it over, and the refusal check (an
 * ImportError naming the file and matching the message).
 */
import { mkdtempSync, readdirSync, readFileSync, rmSync, writeFileSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join } from 'node:path';
import { afterAll, expect } from 'vitest';
import { readImagePath } from '../../preprocess/import/nodeImport.ts';
import { writeNifti } from '../../preprocess/import/writeFormats.ts';
import { ImportError, type Volume } from '../../preprocess/import/volume.ts';
import {
  exportPhantomInputs,
  SMALL_PHANTOM,
  type PhantomInputs,
} from '../../preprocess/import/exportPhantom.ts';

/** A temporary folder for one test file, and its removal (for afterAll). */
export function tempDir(): { dir: string; remove: () => void } {
  const dir = mkdtempSync(join(tmpdir(), 'atrium-import-'));
  return { dir, remove: () => rmSync(dir, { recursive: true, force: true }) };
}

/**
 * This test file's folder, removed after its last test (the hook is registered here), with the
 * fixtures that write into it: a patched NIfTI, and the small phantom's inputs (`phantom-in/`).
 */
export function importDir(): {
  dir: string;
  niftiWith: (name: string, patch: (h: Buffer) => void, cut?: number) => string;
  phantomInputs: () => Promise<PhantomInputs>;
} {
  const { dir, remove } = tempDir();
  afterAll(remove);
  return {
    dir,
    niftiWith: (name, patch, cut = 0) => niftiWith(dir, name, patch, cut),
    phantomInputs: () => exportPhantomInputs(join(dir, 'phantom-in'), SMALL_PHANTOM),
  };
}

export const small = (data?: Float32Array): Volume => ({
  dims: [6, 5, 4],
  spacing: [1.5, 2, 2.5],
  voxelToWorld: [1.5, 0, 0, -4, 0, 2, 0, -5, 0, 0, 2.5, -5, 0, 0, 0, 1],
  data: data ?? Float32Array.from({ length: 120 }, (_, i) => i % 17),
});

export const reject = async (file: string, re: RegExp) => {
  const e = await readImagePath(file).catch((x: unknown) => x);
  expect(e, file).toBeInstanceOf(ImportError);
  expect((e as Error).message).toMatch(re);
};

/** A valid NIfTI's bytes, in `dir`, with a patch applied to its header (and `cut` bytes off). */
export function niftiWith(dir: string, name: string, patch: (h: Buffer) => void, cut = 0): string {
  const ok = join(dir, `ok-${name}.nii`);
  writeNifti(ok, [small()]);
  const b = readFileSync(ok);
  patch(b);
  const f = join(dir, `${name}.nii`);
  writeFileSync(f, cut ? b.subarray(0, b.length - cut) : b);
  return f;
}

/** Two packages are the same: the manifest's text, and every chunk byte for byte. */
export function expectSamePackage(a: string, b: string) {
  const ma = readFileSync(join(a, 'manifest.json'), 'utf8');
  expect(readFileSync(join(b, 'manifest.json'), 'utf8')).toBe(ma);
  const chunks = readdirSync(join(a, 'chunks')).sort();
  expect(readdirSync(join(b, 'chunks')).sort()).toEqual(chunks);
  for (const f of chunks)
    expect(readFileSync(join(b, 'chunks', f)).equals(readFileSync(join(a, 'chunks', f))), f).toBe(
      true,
    );
}
