/**
 * The importer's Node side: files by path (fs.openAsBlob, nothing read until asked), a DICOM
 * folder listed, and itk-wasm's Node functions as the ItkBackend.
 *
 * Inputs are followed through symbolic links before anything reads them (data sets are often
 * laid out as links: git-annex and DataLad, a download cache, a folder of links to the series'
 * files): itk-wasm mounts a file's folder into its own file system, where a link that leads out
 * of it leads nowhere, and the readers fail with false reasons ("image-io could not read it
 * (180800)", GDCM "cannot read its tags"). A study package is not an input: its reader refuses
 * links (studyFs.ts).
 */
import {
  createWriteStream,
  lstatSync,
  mkdtempSync,
  openAsBlob,
  readdirSync,
  readlinkSync,
  realpathSync,
  rmSync,
  statSync,
} from 'node:fs';
import { tmpdir } from 'node:os';
import { basename, dirname, join, resolve, sep } from 'node:path';
import { Readable } from 'node:stream';
import { pipeline } from 'node:stream/promises';
import type { ReadableStream as NodeReadableStream } from 'node:stream/web';
import { readDicomTagsNode } from '@itk-wasm/dicom';
import { defaultParameterMapNode, elastixNode, transformixNode } from '@itk-wasm/elastix';
import { readImageNode } from '@itk-wasm/image-io';
import { IMAGE_EXTENSIONS, type ImportFile, type ItkBackend, type ParameterMap } from './io.ts';
import { ImportError } from './volume.ts';

/**
 * Where `path` really is, every link on the way resolved. Refused, naming the path looked up:
 * nothing there, or a link whose target is missing (a DataLad file not yet fetched).
 */
function realPath(path: string, step: string, what: 'file' | 'folder'): string {
  const abs = resolve(path);
  try {
    return realpathSync(abs);
  } catch (e) {
    const code = (e as NodeJS.ErrnoException).code;
    if (code !== 'ENOENT' && code !== 'ENOTDIR')
      throw new ImportError(step, basename(abs), `${what} cannot be opened: ${abs} (${code})`);
    const link = lstatSync(abs, { throwIfNoEntry: false })?.isSymbolicLink();
    throw new ImportError(
      step,
      basename(abs),
      link
        ? `a dangling symbolic link: ${abs} points to ${resolve(dirname(abs), readlinkSync(abs))}, which does not exist`
        : `${what} not found: ${abs}`,
    );
  }
}

export async function nodeFile(path: string): Promise<ImportFile> {
  // The name is the one the user gave (its extension says the format; a link's target may be a
  // content-addressed name); the path is the real file, which the readers open.
  const name = basename(path);
  const real = realPath(path, 'read', 'file');
  if (!statSync(real).isFile())
    throw new ImportError('read', name, `not a file: ${resolve(path)} is a folder`);
  return {
    name,
    path: real,
    blob: await openAsBlob(real),
    async sibling(rel) {
      // Beside the header as the user laid the files out (a link's folder, not its target's).
      const dir = resolve(dirname(path));
      const p = resolve(dir, rel);
      if (!p.startsWith(dir + sep))
        throw new ImportError('read', name, `data file ${rel} is outside the header's folder`);
      if (!lstatSync(p, { throwIfNoEntry: false })) return null;
      const data = await nodeFile(p);
      // A reader that opens the real header (itself, not a copy: atPath) looks for the data
      // file beside it, under `rel`.
      const q = join(dirname(real), rel);
      const beside =
        extension(real) === extension(name) &&
        lstatSync(q, { throwIfNoEntry: false })?.isFile() &&
        realpathSync(q) === data.path;
      return beside ? data : { ...data, apart: true };
    },
  };
}

export const isDirectory = (p: string) =>
  statSync(p, { throwIfNoEntry: false })?.isDirectory() ?? false;

/**
 * The files of a folder (a DICOM series), hidden ones and subfolders left out, in name order;
 * a link inside it is followed (a dangling one refused by name).
 */
export async function folderFiles(dir: string): Promise<ImportFile[]> {
  const real = realPath(dir, 'read DICOM', 'folder');
  if (!statSync(real).isDirectory())
    throw new ImportError('read DICOM', basename(dir), `not a folder: ${resolve(dir)} is a file`);
  const names = readdirSync(real)
    .filter((f) => !f.startsWith('.'))
    .filter((f) => statSync(join(real, f), { throwIfNoEntry: false })?.isFile() ?? true)
    .sort();
  return Promise.all(names.map((f) => nodeFile(join(real, f))));
}

const extension = (name: string) =>
  IMAGE_EXTENSIONS.find((e) => name.toLowerCase().endsWith(e)) ?? '';

/**
 * `read` given a path itk-wasm opens as `f`: its real path where that ends as its name does (the
 * readers pick their format by the extension), else a copy under its name in a temporary
 * folder, removed after — a file of a content-addressed store (`mr.nii.gz` → `…/blobs/<hash>`),
 * a detached header attached in memory (formats.ts `attached`), a DICOMweb instance in memory.
 */
async function atPath<T>(f: ImportFile, read: (path: string) => Promise<T>): Promise<T> {
  if (f.path && extension(f.path) === extension(f.name)) return read(f.path);
  const dir = mkdtempSync(join(tmpdir(), 'atrium-read-'));
  try {
    const p = join(dir, basename(f.name));
    await pipeline(
      Readable.fromWeb(f.blob.stream() as NodeReadableStream<Uint8Array>),
      createWriteStream(p),
    );
    return await read(p);
  } finally {
    rmSync(dir, { recursive: true, force: true });
  }
}

export const nodeBackend: ItkBackend = {
  readsDetachedData: true,
  readImage: (f) => atPath(f, (p) => readImageNode(p)),
  async readDicomTags(f, tags) {
    return atPath(f, async (p) => (await readDicomTagsNode(p, { tagsToRead: { tags } })).tags);
  },
  readDicomImage: (f) => atPath(f, (p) => readImageNode(p)),
  async defaultParameterMap(kind, o) {
    return (await defaultParameterMapNode(kind, o)).parameterMap as ParameterMap;
  },
  async elastix(pms, fixed, moving) {
    const r = await elastixNode(pms, { fixed, moving });
    return r.transformParameterObject as ParameterMap[];
  },
  async transformix(moving, tp) {
    return (await transformixNode(moving, tp)).result;
  },
};
