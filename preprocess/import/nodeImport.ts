/**
 * The importer over paths, for the CLI, Electron's main process, tests and benches: a DICOM
 * folder or image files in, a package folder out (written beside it and renamed into place, so
 * nothing appears at `out` unless the whole import succeeds).
 */
import { basename } from 'node:path';
import { dirSink } from '../studyFs.ts';
import { folderFiles, isDirectory, nodeBackend, nodeFile } from './nodeIo.ts';
import { ImportError } from './volume.ts';
import { readImageFile } from './formats.ts';
import type { ImportFile, ItkBackend } from './io.ts';
import { importStudy, type ImportInput, type ImportReport } from './pipeline.ts';

export interface ImportOptions extends Omit<ImportInput, 'mr' | 'mrDicomFolder' | 'us' | 'labels'> {
  /** A DICOM cine folder, or a 3D/4D NIfTI, NRRD or MetaImage file (several 3D files: phases). */
  mr: string[];
  us?: string[];
  labels?: string;
  out: string;
}

/** `itk`: where elastix and the readers run (the benchmark's side-by-side swaps in native elastix). */
export async function runImport(
  opt: ImportOptions,
  itk: ItkBackend = nodeBackend,
): Promise<ImportReport> {
  const { mr, us, labels, out, ...rest } = opt;
  const folder = mr.length === 1 && isDirectory(mr[0]!);
  // One .dcm file is a DICOM series of one file (a multi-frame file says what it is).
  const single = mr.length === 1 && !folder && isDicomName(mr[0]!);
  const input: ImportInput = {
    ...rest,
    mr: folder ? await folderFiles(mr[0]!) : await Promise.all(mr.map(nodeFile)),
    ...(folder || single ? { mrDicomFolder: basename(mr[0]!) } : {}),
    ...(us?.length ? { us: await ultrasoundFiles(us) } : {}),
    ...(labels ? { labels: await nodeFile(labels) } : {}),
  };
  return importStudy(input, dirSink(out), itk);
}

const isDicomName = (p: string) => /\.(dcm|dicom)$/i.test(p);
/** Ultrasound paths: image files, DICOM files, or one folder of DICOM files. */
async function ultrasoundFiles(paths: string[]): Promise<ImportFile[]> {
  if (paths.length === 1 && isDirectory(paths[0]!)) {
    const files = await folderFiles(paths[0]!);
    if (!files.length)
      throw new ImportError('read ultrasound', basename(paths[0]!), 'an empty folder');
    return files;
  }
  return Promise.all(paths.map(nodeFile));
}

/** One image file by path, through the same checks as the importer. */
export async function readImagePath(path: string) {
  return readImageFile(await nodeFile(path), nodeBackend);
}
