/**
 * The importer's Node side: files by path (fs.openAsBlob, nothing read until asked), a DICOM
 * folder listed, and itk-wasm's Node functions as the ItkBackend.
 */
import { openAsBlob, readdirSync, statSync } from 'node:fs';
import { basename, dirname, join, resolve, sep } from 'node:path';
import { readDicomTagsNode } from '@itk-wasm/dicom';
import { defaultParameterMapNode, elastixNode, transformixNode } from '@itk-wasm/elastix';
import { readImageNode } from '@itk-wasm/image-io';
import type { ImportFile, ItkBackend, ParameterMap } from './io.ts';
import { ImportError } from './volume.ts';

export async function nodeFile(path: string): Promise<ImportFile> {
  const name = basename(path);
  const st = statSync(path, { throwIfNoEntry: false });
  if (!st?.isFile()) throw new ImportError('read', name, 'file not found');
  return {
    name,
    path,
    blob: await openAsBlob(path),
    async sibling(rel) {
      const dir = resolve(dirname(path));
      const p = resolve(dir, rel);
      if (!p.startsWith(dir + sep))
        throw new ImportError('read', name, `data file ${rel} is outside the header's folder`);
      if (!statSync(p, { throwIfNoEntry: false })?.isFile()) return null;
      return nodeFile(p);
    },
  };
}

export const isDirectory = (p: string) =>
  statSync(p, { throwIfNoEntry: false })?.isDirectory() ?? false;

/** The files of a folder (a DICOM series), hidden ones left out, in name order. */
export async function folderFiles(dir: string): Promise<ImportFile[]> {
  if (!isDirectory(dir)) throw new ImportError('read DICOM', basename(dir), 'folder not found');
  const names = readdirSync(dir)
    .filter((f) => !f.startsWith('.') && statSync(join(dir, f)).isFile())
    .sort();
  return Promise.all(names.map((f) => nodeFile(join(dir, f))));
}

const pathOf = (f: ImportFile) => {
  if (!f.path) throw new Error(`${f.name} has no path (the Node backend reads from disk)`);
  return f.path;
};

export const nodeBackend: ItkBackend = {
  readsDetachedData: true,
  readImage: (f) => readImageNode(pathOf(f)),
  async readDicomTags(f, tags) {
    return (await readDicomTagsNode(pathOf(f), { tagsToRead: { tags } })).tags;
  },
  readDicomImage: (f) => readImageNode(pathOf(f)),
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
