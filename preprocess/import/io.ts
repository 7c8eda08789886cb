/**
 * What the importer reads through, so the same pipeline runs in Node (the CLI, Electron's main
 * process) and in a browser Web Worker (the in-app import of the browser build):
 *   ImportFile — a named Blob (node: fs.openAsBlob; browser: the picked File); headers are read
 *     from slices of it and compressed data through DecompressionStream, both in either place.
 *   ItkBackend — the itk-wasm calls (image-io, dicom, elastix): the Node functions in
 *     nodeIo.ts, the browser functions (pipelines from our own origin, run in the calling
 *     worker) in app/renderer/import/.
 * Nothing here imports Node.
 */
import type { Image } from 'itk-wasm';
import { ImportError } from './volume.ts';

export interface ImportFile {
  /** The file's name (messages, and its format from the extension). */
  name: string;
  blob: Blob;
  /** Where Node's itk-wasm readers open it; absent in the browser. */
  path?: string;
  /**
   * A file a header names (a NRRD `data file`, a MetaImage `ElementDataFile`) beside this one;
   * null when there is none. Refuses names that leave the header's folder.
   */
  sibling?(rel: string): Promise<ImportFile | null>;
  /**
   * Set on a data file `sibling` found where a reader opening the header by its path would not
   * (the header and its data are links into different folders): the header is then attached.
   */
  apart?: boolean;
}

/**
 * What an itk-wasm call that failed says, in one line: a C++ exception reaches JavaScript as a
 * bare number (a pointer), which tells a user nothing.
 */
export const wasmFailure = (e: unknown): string =>
  typeof e === 'number'
    ? 'its reader raised an exception without a message'
    : (String((e as Error)?.message ?? e).split('\n')[0] ?? '').slice(0, 200);

export type ParameterMap = Record<string, string[]>;

export interface ItkBackend {
  /** A NIfTI, NRRD or MetaImage file (detached data already attached by the caller where needed). */
  readImage(file: ImportFile, format: 'nifti' | 'nrrd' | 'meta'): Promise<Image>;
  /** The values of the given DICOM tags ('gggg|eeee'). */
  readDicomTags(file: ImportFile, tags: string[]): Promise<[string, string][]>;
  /** The pixels of one DICOM image file. */
  readDicomImage(file: ImportFile): Promise<Image>;
  /** Whether readImage opens detached NRRD/MetaImage data by itself (Node reads from disk). */
  readsDetachedData: boolean;
  defaultParameterMap(
    kind: 'rigid' | 'bspline',
    o: { numberOfResolutions: number; finalGridSpacing?: number },
  ): Promise<ParameterMap>;
  /** The transform parameter object of registering moving to fixed. */
  elastix(pms: ParameterMap[], fixed: Image, moving: Image): Promise<ParameterMap[]>;
  transformix(moving: Image, tp: ParameterMap[]): Promise<Image>;
}

/** Extensions the image readers take; anything else in a folder is taken for DICOM. */
export const IMAGE_EXTENSIONS = ['.nii', '.nii.gz', '.nrrd', '.nhdr', '.mha', '.mhd'];
export const isImageName = (name: string) =>
  IMAGE_EXTENSIONS.some((e) => name.toLowerCase().endsWith(e));

/** The first `n` bytes of a file (fewer if it is shorter). */
export async function head(file: ImportFile, n: number, from = 0): Promise<Uint8Array> {
  return new Uint8Array(await file.blob.slice(from, from + n).arrayBuffer());
}

export async function bytesOf(file: ImportFile): Promise<Uint8Array> {
  return new Uint8Array(await file.blob.arrayBuffer());
}

/**
 * Stream a compressed file (gzip, or zlib as MetaImage writes it) from byte `skip`, stopping once
 * `cap` bytes have come out: their count, and the first `keep` of them. Nothing else is kept.
 */
export async function decompress(
  file: ImportFile,
  o: {
    skip?: number;
    zlib?: boolean;
    cap: number;
    keep?: number;
    /** Sees every decompressed chunk in order (a scan that keeps nothing). */
    visit?: (chunk: Uint8Array) => void;
  },
): Promise<{ length: number; head: Uint8Array }> {
  const keep = new Uint8Array(o.keep ?? 0);
  let length = 0;
  const reader = file.blob
    .slice(o.skip ?? 0)
    .stream()
    .pipeThrough(new DecompressionStream(o.zlib ? 'deflate' : 'gzip'))
    .getReader();
  try {
    for (;;) {
      const { done, value } = await reader.read();
      if (done) break;
      if (length < keep.length) keep.set(value.subarray(0, keep.length - length), length);
      o.visit?.(length + value.length > o.cap ? value.subarray(0, o.cap - length) : value);
      length += value.length;
      if (length >= o.cap) break;
    }
  } catch (e) {
    throw new ImportError(
      'read',
      file.name,
      `compressed data is damaged (${(e as Error).message})`,
    );
  } finally {
    void reader.cancel().catch(() => {});
  }
  return { length, head: keep.subarray(0, Math.min(length, keep.length)) };
}

/** A data file a header names may not leave the header's folder (no `..`, no absolute path). */
export function plainRelative(rel: string): boolean {
  if (!rel || rel.startsWith('/') || rel.startsWith('\\') || /^[a-zA-Z]:/.test(rel)) return false;
  return rel.split(/[\\/]/).every((p) => p !== '..' && p !== '');
}

/**
 * In-memory files (the browser's picked files): `sibling` finds another of the set by its
 * relative name, only by a plain relative name.
 */
export function memoryFiles(files: { name: string; blob: Blob }[]): ImportFile[] {
  const byName = new Map<string, ImportFile>();
  const out = files.map((f) => {
    const file: ImportFile = {
      name: f.name,
      blob: f.blob,
      async sibling(rel) {
        if (!plainRelative(rel))
          throw new ImportError('read', f.name, `data file ${rel} is outside the header's folder`);
        return byName.get(rel.replace(/\\/g, '/')) ?? null;
      },
    };
    byName.set(f.name, file);
    return file;
  });
  return out;
}
