/**
 * Readers for NIfTI-1 (.nii, .nii.gz), NRRD (.nrrd, .nhdr) and MetaImage (.mha, .mhd). Each
 * header is parsed and checked here first — dimension and voxel caps, finite positive spacing,
 * a non-singular orientation, the declared data size against the file's, contradictory fields
 * (a NIfTI sform whose scale disagrees with pixdim) — and only then does @itk-wasm/image-io read
 * the voxels (the NIfTI header's checks are nifti.ts's). A 4D file's time step is read with the
 * header (the MR's heart rate stands on it). Every refusal is an ImportError naming the file and
 * the field. Files are ImportFiles (named Blobs), so the same code runs in Node and
 * in the browser's import worker.
 */
import { decompress, head, wasmFailure, type ImportFile, type ItkBackend } from './io.ts';
import { latin1, MAX_HEADER, type FrameStep, type Header } from './header.ts';
import { niftiHeader, TWO_FILE_NIFTI, type GeometrySource, type Purpose } from './nifti.ts';

import { checkGeometry, fromItk, ImportError, type Volume } from './volume.ts';

export type { Header } from './header.ts';
export { GEOMETRY_SOURCES, type GeometrySource, type Purpose } from './nifti.ts';

/** Text header up to the first empty line (NRRD) or ElementDataFile (MetaImage). */
async function textHeader(
  file: ImportFile,
  end: (line: string) => boolean,
): Promise<{ lines: string[]; bytes: number }> {
  const text = latin1(await head(file, MAX_HEADER));
  const lines: string[] = [];
  let off = 0;
  for (;;) {
    const nl = text.indexOf('\n', off);
    if (nl < 0)
      throw new ImportError('read', file.name, `no end of header in the first ${MAX_HEADER} bytes`);
    const line = text.slice(off, nl).replace(/\r$/, '');
    off = nl + 1;
    if (end(line)) {
      lines.push(line);
      return { lines, bytes: off };
    }
    lines.push(line);
  }
}

const TYPE_BYTES: Record<string, number> = {
  uchar: 1,
  'unsigned char': 1,
  uint8: 1,
  MET_UCHAR: 1,
  char: 1,
  int8: 1,
  'signed char': 1,
  MET_CHAR: 1,
  short: 2,
  int16: 2,
  ushort: 2,
  uint16: 2,
  'unsigned short': 2,
  MET_SHORT: 2,
  MET_USHORT: 2,
  int: 4,
  int32: 4,
  uint: 4,
  uint32: 4,
  'unsigned int': 4,
  MET_INT: 4,
  MET_UINT: 4,
  float: 4,
  MET_FLOAT: 4,
  double: 8,
  MET_DOUBLE: 8,
};

function numbers(v: string | undefined, n: number, name: string, field: string): number[] {
  const xs = (v ?? '').trim().split(/\s+/).map(Number);
  if (!v || xs.length < n || xs.slice(0, n).some((x) => Number.isNaN(x)))
    throw new ImportError(
      'read',
      name,
      `${field} must hold ${n} numbers (got ${JSON.stringify((v ?? '').slice(0, 60))})`,
    );
  return xs.slice(0, n);
}

/** The data file a detached header names, beside it (ImportFile.sibling refuses escapes). */
async function dataFile(file: ImportFile, rel: string): Promise<ImportFile> {
  const f = await file.sibling?.(rel);
  if (!f) throw new ImportError('read', file.name, `data file ${rel} not found beside the header`);
  return f;
}

async function nrrdHeader(file: ImportFile): Promise<Header> {
  const name = file.name;
  const { lines, bytes } = await textHeader(file, (l) => l === '');
  if (!/^NRRD000[1-5]$/.test(lines[0] ?? ''))
    throw new ImportError('read', name, 'not a NRRD file (magic)');
  const f = new Map<string, string>();
  for (const l of lines.slice(1)) {
    if (l.startsWith('#') || !l.includes(':')) continue;
    const i = l.indexOf(':');
    f.set(
      l.slice(0, i).trim().toLowerCase(),
      l
        .slice(i + 1)
        .replace(/^=/, '')
        .trim(),
    );
  }
  const dim = Number(f.get('dimension'));
  if (!(dim >= 2 && dim <= 4))
    throw new ImportError('read', name, `dimension is ${f.get('dimension')}`);
  const sizes = numbers(f.get('sizes'), dim, name, 'sizes');
  const bpv = TYPE_BYTES[f.get('type') ?? ''];
  if (!bpv) throw new ImportError('read', name, `type ${f.get('type')} is not supported`);
  let spacing = [1, 1, 1];
  let direction = [1, 0, 0, 0, 1, 0, 0, 0, 1];
  const sd = f.get('space directions');
  if (sd) {
    const vecs = [...sd.matchAll(/\(([^)]*)\)/g)].map((m) => m[1]!.split(',').map(Number));
    if (
      vecs.length < Math.min(dim, 3) ||
      vecs.some((v) => v.length !== 3 || v.some((x) => !Number.isFinite(x)))
    )
      throw new ImportError('read', name, 'space directions must be finite 3-vectors');
    spacing = vecs.slice(0, 3).map((v) => Math.hypot(...v));
    direction = [0, 1, 2].flatMap((r) => [0, 1, 2].map((c) => vecs[c]![r]! / (spacing[c] || 1)));
  } else if (f.get('spacings'))
    spacing = numbers(f.get('spacings'), Math.min(dim, 3), name, 'spacings');
  while (spacing.length < 3) spacing.push(1);
  const size = [...sizes, 1, 1, 1].slice(0, 4);
  checkGeometry(name, size.slice(0, 3), spacing, direction);
  const enc = (f.get('encoding') ?? 'raw').toLowerCase();
  if (enc !== 'raw' && enc !== 'gzip' && enc !== 'gz')
    throw new ImportError('read', name, `encoding ${enc} is not supported`);
  const rel = f.get('data file') ?? f.get('datafile');
  const data = rel ? { file: await dataFile(file, rel), lines } : null;
  const h = await voxelBytes('nrrd', size, spacing, direction, bpv, {
    file: data?.file ?? file,
    skip: rel ? 0 : bytes,
    zipped: enc === 'raw' ? null : 'gzip',
    detached: data,
  });
  const frameStep = size[3]! > 1 ? nrrdFrameStep(f) : undefined;
  return frameStep ? { ...h, frameStep } : h;
}

/** NRRD kinds the 4th axis may have and still be time (the rest are components: vector, list…). */
const NRRD_TIME_KINDS = new Set(['time', 'domain', 'none', '???']);

/**
 * A 4D NRRD's time step: the 4th `spacings` (its `space directions` entry is `none`), in its
 * `units` (none given: seconds or milliseconds, told apart by the rate), where `kinds` lets
 * the axis be time.
 */
function nrrdFrameStep(f: Map<string, string>): FrameStep | undefined {
  const kind = (f.get('kinds') ?? '').trim().split(/\s+/)[3]?.toLowerCase();
  if (kind && !NRRD_TIME_KINDS.has(kind)) return undefined;
  const dt = Number((f.get('spacings') ?? '').trim().split(/\s+/)[3]);
  if (!(Number.isFinite(dt) && dt > 0)) return undefined;
  const units = [...(f.get('units') ?? '').matchAll(/"([^"]*)"/g)].map((m) => m[1]!.trim());
  const u = (units[3] ?? '').toLowerCase();
  const unit = !u
    ? 'either'
    : /^(s|sec|secs|seconds?)$/.test(u)
      ? 's'
      : /^(ms|msec|msecs|milliseconds?)$/.test(u)
        ? 'ms'
        : /^(us|µs|μs|usec|usecs|microseconds?)$/.test(u)
          ? 'us'
          : null;
  return { value: dt, unit, field: 'the 4th spacings' };
}

/**
 * The end of a text header's check (NRRD's, MetaImage's): the bytes the voxels take, and the
 * bytes their file holds past `skip` (once inflated, where `zipped` says how); `detached`, the
 * data file beside a detached header.
 */
async function voxelBytes(
  format: 'nrrd' | 'meta',
  size: number[],
  spacing: number[],
  direction: number[],
  bpv: number,
  data: {
    file: ImportFile;
    skip: number;
    zipped: 'gzip' | 'zlib' | null;
    detached: { file: ImportFile; lines: string[] } | null;
  },
): Promise<Header> {
  const { file, skip, zipped, detached } = data;
  const declared = size.reduce((a, b) => a * b, 1) * bpv;
  const available =
    zipped === null
      ? file.blob.size - skip
      : (await decompress(file, { skip, zlib: zipped === 'zlib', cap: declared })).length;
  return {
    format,
    size: size as Header['size'],
    spacing: spacing as Header['spacing'],
    direction,
    bytesPerVoxel: bpv,
    declaredBytes: declared,
    availableBytes: available,
    ...(detached ? { detached: { data: detached.file, lines: detached.lines } } : {}),
    warnings: [],
  };
}

async function metaHeader(file: ImportFile): Promise<Header> {
  const name = file.name;
  const { lines, bytes } = await textHeader(file, (l) => /^\s*ElementDataFile\s*=/.test(l));
  const f = new Map<string, string>();
  for (const l of lines) {
    const i = l.indexOf('=');
    if (i > 0) f.set(l.slice(0, i).trim(), l.slice(i + 1).trim());
  }
  const dim = Number(f.get('NDims'));
  if (!(dim >= 2 && dim <= 4)) throw new ImportError('read', name, `NDims is ${f.get('NDims')}`);
  const size = [...numbers(f.get('DimSize'), dim, name, 'DimSize'), 1, 1].slice(0, 4);
  const spacing = [
    ...numbers(
      f.get('ElementSpacing') ?? f.get('ElementSize') ?? Array(dim).fill(1).join(' '),
      dim,
      name,
      'ElementSpacing',
    ),
    1,
  ].slice(0, 3);
  let direction = [1, 0, 0, 0, 1, 0, 0, 0, 1];
  const tm = f.get('TransformMatrix') ?? f.get('Rotation') ?? f.get('Orientation');
  if (tm && dim >= 3) {
    const m = numbers(tm, 9, name, 'TransformMatrix');
    // MetaImage stores the direction column by column.
    direction = [0, 1, 2].flatMap((r) => [0, 1, 2].map((c) => m[c * 3 + r]!));
  }
  checkGeometry(name, size.slice(0, 3), spacing, direction);
  const bpv = TYPE_BYTES[f.get('ElementType') ?? ''];
  if (!bpv)
    throw new ImportError('read', name, `ElementType ${f.get('ElementType')} is not supported`);
  const compressed = /^true$/i.test(f.get('CompressedData') ?? 'False');
  const df = f.get('ElementDataFile') ?? '';
  if (/^LIST/i.test(df) || /%/.test(df))
    throw new ImportError('read', name, 'ElementDataFile lists are not supported');
  const local = df === 'LOCAL';
  const data = local ? null : { file: await dataFile(file, df), lines };
  const h = await voxelBytes('meta', size, spacing, direction, bpv, {
    file: data?.file ?? file,
    skip: local ? bytes : 0,
    zipped: compressed ? 'zlib' : null,
    detached: data,
  });
  // A 4D file's 4th ElementSpacing: MetaImage has no time unit (seconds or milliseconds).
  const dt =
    dim === 4 && size[3]! > 1 ? Number(f.get('ElementSpacing')?.trim().split(/\s+/)[3]) : NaN;
  return Number.isFinite(dt) && dt > 0
    ? { ...h, frameStep: { value: dt, unit: 'either', field: 'the 4th ElementSpacing' } }
    : h;
}

export function formatOf(file: string): Header['format'] {
  const f = file.toLowerCase();
  if (f.endsWith('.nii') || f.endsWith('.nii.gz')) return 'nifti';
  if (f.endsWith('.hdr') || f.endsWith('.img')) throw new ImportError('read', file, TWO_FILE_NIFTI);
  if (f.endsWith('.nrrd') || f.endsWith('.nhdr')) return 'nrrd';
  if (f.endsWith('.mha') || f.endsWith('.mhd')) return 'meta';
  throw new ImportError(
    'read',
    file,
    'unknown format (expected .nii, .nii.gz, .nrrd, .nhdr, .mha, .mhd or a DICOM folder)',
  );
}

/** Parse and check a header; nothing of the voxel data is allocated. */
export async function inspectImage(
  file: ImportFile,
  purpose: Purpose = 'image',
  geometry?: GeometrySource,
): Promise<Header> {
  const format = formatOf(file.name);
  const h =
    format === 'nifti'
      ? await niftiHeader(file, purpose, geometry)
      : format === 'nrrd'
        ? await nrrdHeader(file)
        : await metaHeader(file);
  if (h.availableBytes < h.declaredBytes)
    throw new ImportError(
      'read',
      file.name,
      `the header declares ${h.declaredBytes} bytes of voxels, the file holds ${Math.max(0, h.availableBytes)} (truncated)`,
    );
  return h;
}

/**
 * A detached header and its data file as one attached file (NRRD: the header, a blank line, the
 * data; MetaImage: the header with ElementDataFile = LOCAL, then the data), for readers that
 * take one file of bytes.
 */
export function attached(file: ImportFile, h: Header): ImportFile {
  if (!h.detached) return file;
  const { data, lines } = h.detached;
  const text =
    h.format === 'nrrd'
      ? [...lines.filter((l) => !/^data ?file\s*:/i.test(l) && l !== ''), '', ''].join('\n')
      : [...lines.slice(0, -1), 'ElementDataFile = LOCAL', ''].join('\n');
  const base = file.name.replace(/\.(nhdr|mhd)$/i, '');
  return {
    name: `${base}${h.format === 'nrrd' ? '.nrrd' : '.mha'}`,
    blob: new Blob([new TextEncoder().encode(text), data.blob]),
  };
}

/** Read a 3D or 4D image file into 3D volumes (one per frame), after inspectImage accepts it. */
export async function readImageFile(
  file: ImportFile,
  itk: ItkBackend,
  o: { purpose?: Purpose; warnings?: string[]; geometry?: GeometrySource } = {},
): Promise<Volume[]> {
  const h = await inspectImage(file, o.purpose, o.geometry);
  o.warnings?.push(...h.warnings);
  if (h.format === 'nifti' && h.nanVoxels)
    throw new ImportError(
      'read',
      file.name,
      `${h.nanVoxels} of ${h.size.reduce((a, b) => a * b, 1)} voxels are NaN (the first is voxel ${h.firstNan}): a reader would make them 0 silently — fill or mask them first`,
    );
  let image;
  try {
    // Attached where the reader cannot find the data beside the header (io.ts `apart`).
    const whole = itk.readsDetachedData && !h.detached?.data.apart;
    image = await itk.readImage(whole ? file : attached(file, h), h.format);
  } catch (e) {
    throw new ImportError('read', file.name, `image-io could not read it (${wasmFailure(e)})`);
  }
  const vols = fromItk(image, file.name);
  // The user's choice of geometry replaces the reader's (ITK picks by its own rules).
  if (h.voxelToWorld)
    for (const v of vols) {
      v.voxelToWorld = [...h.voxelToWorld];
      v.spacing = [...h.spacing];
    }
  for (const v of vols)
    for (let i = 0; i < v.data.length; i++)
      if (!Number.isFinite(v.data[i]!))
        throw new ImportError('read', file.name, `voxel ${i} is not finite`);
  return vols;
}
