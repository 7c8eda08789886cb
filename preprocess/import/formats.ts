/**
 * Readers for NIfTI-1 (.nii, .nii.gz), NRRD (.nrrd, .nhdr) and MetaImage (.mha, .mhd). Each
 * header is parsed and checked here first — dimension and voxel caps, finite positive spacing,
 * a non-singular orientation, the declared data size against the file's, contradictory fields
 * (a NIfTI sform whose scale disagrees with pixdim) — and only then does @itk-wasm/image-io read
 * the voxels. Every refusal is an ImportError naming the file and the field. Files are ImportFiles
 * (named Blobs), so the same code runs in Node and in the browser's import worker.
 */
import { decompress, head, type ImportFile, type ItkBackend } from './io.ts';
import { checkGeometry, fromItk, ImportError, type Volume } from './volume.ts';

const MAX_HEADER = 64 * 1024;
const MAX_FRAMES = 256;

export interface Header {
  format: 'nifti' | 'nrrd' | 'meta';
  /** i, j, k and frames (the 4th dimension; 1 for a 3D file). */
  size: [number, number, number, number];
  spacing: [number, number, number];
  /** Row-major 3×3 (direction cosines, or the scaled matrix where a format stores one). */
  direction: number[];
  bytesPerVoxel: number;
  /** Raw bytes the header promises, and the bytes the file (or its gzip stream) has. */
  declaredBytes: number;
  availableBytes: number;
  /** A detached header's data file, and the header's lines (to attach it where needed). */
  detached?: { data: ImportFile; lines: string[] };
  /** What the import log says about the file without refusing it (no orientation…). */
  warnings: string[];
  /** The geometry a user chose over the reader's (--geometry), voxel → LPS world, row-major 4×4. */
  voxelToWorld?: number[];
  /** NIfTI float data: how many voxels are NaN, and the first one's index. */
  nanVoxels?: number;
  firstNan?: number;
}

/**
 * Counts NaN among float voxels streamed past it in chunks (the file from byte 0: the voxels
 * start at `from`), a voxel split across chunks included.
 */
function nanCounter(bytes: 4 | 8, le: boolean, from: number, length: number) {
  let pos = 0, // the file offset of the next byte seen
    voxel = 0,
    count = 0,
    first = -1,
    pending = 0; // bytes of a voxel split across chunks
  const part = new Uint8Array(bytes);
  const partView = new DataView(part.buffer);
  const value = (dv: DataView, o: number) =>
    bytes === 4 ? dv.getFloat32(o, le) : dv.getFloat64(o, le);
  const check = (v: number) => {
    if (v !== v) {
      if (first < 0) first = voxel;
      count++;
    }
    voxel++;
  };
  const visit = (chunk: Uint8Array) => {
    const at = pos;
    pos += chunk.length;
    let i = Math.max(0, from - at);
    const end = Math.min(chunk.length, from + length - at);
    while (pending > 0 && i < end) {
      part[pending++] = chunk[i++]!;
      if (pending === bytes) {
        check(value(partView, 0));
        pending = 0;
      }
    }
    const dv = new DataView(chunk.buffer, chunk.byteOffset, chunk.byteLength);
    for (; i + bytes <= end; i += bytes) check(value(dv, i));
    while (i < end) part[pending++] = chunk[i++]!;
  };
  return {
    visit,
    get count() {
      return count;
    },
    get first() {
      return first;
    },
  };
}

/** Stream an uncompressed file's bytes (up to `cap`) past `visit`. */
async function visitBlob(file: ImportFile, visit: (c: Uint8Array) => void, cap: number) {
  const reader = file.blob.slice(0, cap).stream().getReader();
  for (;;) {
    const { done, value } = await reader.read();
    if (done) break;
    visit(value);
  }
}

/** NIfTI intents whose 4th/5th dimension is not time (vectors, matrices, labels, meshes). */
const NOT_PHASES: Record<number, string> = {
  1002: 'LABEL',
  1003: 'NEURONAME',
  1004: 'GENMATRIX',
  1005: 'SYMMATRIX',
  1006: 'DISPVECT (a displacement field)',
  1007: 'VECTOR',
  1008: 'POINTSET',
  1009: 'TRIANGLE',
  1010: 'QUATERNION',
  2002: 'NODE_INDEX',
  2003: 'RGB_VECTOR',
  2004: 'RGBA_VECTOR',
  2005: 'SHAPE',
};
/** Intents a label map may carry. */
const LABEL_INTENTS = new Set([1002, 1003]);

/** How far from perpendicular two grid axes may be (rad): beyond it the grid is sheared. */
const SHEAR_TOLERANCE = 1e-3;

const NIFTI_TYPES: Record<number, number> = {
  2: 1,
  4: 2,
  8: 4,
  16: 4,
  64: 8,
  256: 1,
  512: 2,
  768: 4,
};

async function niftiHeader(
  file: ImportFile,
  purpose: Purpose,
  geometry?: GeometrySource,
): Promise<Header> {
  const name = file.name;
  const gz = name.toLowerCase().endsWith('.gz');
  const h = gz ? (await decompress(file, { cap: 352, keep: 352 })).head : await head(file, 352);
  const fail = (p: string): never => {
    throw new ImportError('read', name, p);
  };
  if (h.length < 348) fail(`header is ${h.length} bytes, NIfTI-1 needs 348 (truncated?)`);
  const dv = new DataView(h.buffer, h.byteOffset, h.byteLength);
  const le = dv.getInt32(0, true) === 348;
  if (!le && dv.getInt32(0, false) !== 348) fail('sizeof_hdr is not 348: not a NIfTI-1 file');
  const i16 = (o: number) => dv.getInt16(o, le);
  const f32 = (o: number) => dv.getFloat32(o, le);
  const magic = latin1(h.subarray(344, 348));
  if (magic !== 'n+1\0' && magic !== 'ni1\0') fail(`magic is ${JSON.stringify(magic)}`);
  if (magic === 'ni1\0') fail(TWO_FILE_NIFTI);
  const warnings: string[] = [];
  const intent = i16(68);
  if (NOT_PHASES[intent] && !(purpose === 'labels' && LABEL_INTENTS.has(intent)))
    fail(
      `intent ${NOT_PHASES[intent]} (${intent}): its extra dimension holds components, not cardiac phases — ${purpose === 'labels' ? 'a label map is one 3D volume of integer labels' : 'pass a scalar 3D or 4D (time) image'}`,
    );
  const ndim = i16(40);
  if (ndim === 5 && i16(50) > 1)
    fail(`dim[5] is ${i16(50)}: a 5th dimension holds vector components, not cardiac phases`);
  if (ndim < 2 || ndim > 4) fail(`dim[0] is ${ndim}: 2 to 4 dimensions supported`);
  const dims = [1, 2, 3, 4].map((i) => (i <= ndim ? i16(40 + 2 * i) : 1));
  if (dims.some((d) => d < 1)) fail(`dim is [${dims.join(', ')}]: sizes must be positive`);
  if (dims[3]! > MAX_FRAMES) fail(`dim[4] is ${dims[3]}, over ${MAX_FRAMES} frames`);
  const datatype = i16(70);
  const bpv = NIFTI_TYPES[datatype];
  if (!bpv) fail(`datatype ${datatype} is not a supported scalar type`);
  const pixdim = [1, 2, 3].map((i) => f32(76 + 4 * i));
  const voxOffset = f32(108);
  if (!Number.isFinite(voxOffset) || voxOffset < 348) fail(`vox_offset is ${voxOffset}`);
  const qformCode = i16(252),
    sformCode = i16(254);
  let direction = [1, 0, 0, 0, 1, 0, 0, 0, 1];
  if (qformCode <= 0 && sformCode <= 0)
    warnings.push(
      `${name}: no orientation (qform_code and sform_code are 0): the voxel axes are taken as the patient's x, y, z at pixdim spacing — check left/right before planning`,
    );
  // The geometry a user chose (--geometry) where the header contradicts itself, as a voxel →
  // LPS world matrix (NIfTI stores RAS: x and y negated).
  let chosen: number[] | undefined;
  const lps = (m: number[][]) => [
    ...m.flatMap((r, i) => (i < 2 ? r.map((v) => -v) : r)),
    0,
    0,
    0,
    1,
  ];
  const srow = [280, 296, 312].map((o) => [0, 1, 2, 3].map((c) => f32(o + 4 * c)));
  if (geometry === 'sform' && sformCode <= 0) fail('--geometry sform: this file has no sform');
  if (geometry === 'qform' && qformCode <= 0) fail('--geometry qform: this file has no qform');
  if (geometry === 'sform') chosen = lps(srow);
  if (geometry === 'qform') chosen = lps(qformMatrix(dv, le, pixdim));
  if (sformCode > 0 && geometry !== 'sform' && geometry !== 'qform') {
    const norms = [0, 1, 2].map((c) => Math.hypot(srow[0]![c]!, srow[1]![c]!, srow[2]![c]!));
    for (let c = 0; c < ndim && c < 3 && !geometry; c++) {
      const p = Math.abs(pixdim[c]!);
      if (Number.isFinite(p) && p > 0 && Math.abs(norms[c]! - p) > 1e-3 * Math.max(1, p))
        fail(
          `sform column ${c + 1} has scale ${norms[c]!.toFixed(4)} mm but pixdim[${c + 1}] is ${p} mm (contradictory header): say which to trust — --geometry sform (its ${norms[c]!.toFixed(3)} mm)${qformCode > 0 ? ', --geometry qform (the qform with pixdim)' : ''} or --geometry pixdim (pixdim's ${p} mm along the sform's axes)`,
        );
    }
    if (geometry === 'pixdim')
      chosen = lps(
        srow.map((r) =>
          [0, 1, 2].map((c) => (r[c]! / (norms[c] || 1)) * Math.abs(pixdim[c]!)).concat(r[3]!),
        ),
      );
  }
  if (chosen) {
    const norms = [0, 1, 2].map((c) => Math.hypot(chosen![c]!, chosen![4 + c]!, chosen![8 + c]!));
    direction = [0, 1, 2].flatMap((r) =>
      [0, 1, 2].map((c) => chosen![4 * r + c]! / (norms[c] || 1)),
    );
    warnings.push(
      `${name}: geometry from the ${geometry} (--geometry), spacing ${norms.map((v) => v.toFixed(3)).join(' × ')} mm`,
    );
  } else if (sformCode > 0) {
    const norms = [0, 1, 2].map((c) => Math.hypot(srow[0]![c]!, srow[1]![c]!, srow[2]![c]!));
    direction = [0, 1, 2].flatMap((r) => [0, 1, 2].map((c) => srow[r]![c]! / (norms[c]! || 1)));
  }
  if (chosen || sformCode > 0) {
    // A sheared sform (gantry tilt): ITK would fall back to the qform and place the volume
    // wrong by the tilt, silently. Atrium's grids are orthogonal: refused, by name and angle.
    const col = (c: number) => [0, 1, 2].map((r) => direction[3 * r + c]!);
    for (const [a, b] of [
      [0, 1],
      [0, 2],
      [1, 2],
    ] as const) {
      const cos = col(a).reduce((acc, v, r) => acc + v * col(b)[r]!, 0);
      const off = Math.abs(Math.asin(Math.max(-1, Math.min(1, cos))));
      if (off > SHEAR_TOLERANCE)
        fail(
          `the sform is sheared: its ${'ijk'[a]} and ${'ijk'[b]} axes are ${((off * 180) / Math.PI).toFixed(1)}° from perpendicular (a gantry tilt) — Atrium keeps grids orthogonal and will not drop the shear silently: resample the volume onto an orthogonal grid first (dcm2niix does so for tilted series; or ITK/3D Slicer's resample) and import that`,
        );
    }
  }
  const spacing = chosen
    ? [0, 1, 2].map((c) => Math.hypot(chosen![c]!, chosen![4 + c]!, chosen![8 + c]!))
    : pixdim.map(Math.abs);
  checkGeometry(name, dims.slice(0, 3), spacing, direction);
  const declared = dims.reduce((a, b) => a * b, 1) * bpv!;
  const cap = Math.ceil(voxOffset) + declared;
  // Float voxels are scanned for NaN on the way (ITK's reader would turn them into 0).
  const nan =
    datatype === 16 || datatype === 64
      ? nanCounter(datatype === 16 ? 4 : 8, le, Math.ceil(voxOffset), declared)
      : null;
  const available = gz
    ? (await decompress(file, { cap, visit: nan?.visit })).length - Math.ceil(voxOffset)
    : file.blob.size - Math.ceil(voxOffset);
  if (nan && !gz) await visitBlob(file, nan.visit, cap);
  return {
    ...(nan?.count ? { nanVoxels: nan.count, firstNan: nan.first } : {}),
    format: 'nifti',
    size: dims as Header['size'],
    spacing: spacing as Header['spacing'],
    ...(chosen && { voxelToWorld: chosen }),
    direction,
    bytesPerVoxel: bpv!,
    declaredBytes: declared,
    availableBytes: available,
    warnings,
  };
}

const TWO_FILE_NIFTI =
  'a two-file NIfTI (.hdr + .img) is not read: make it one .nii or .nii.gz (nibabel: nib.save(nib.load(path), "x.nii.gz"); FSL: fslchfiletype NIFTI_GZ)';

/** Which of a NIfTI header's geometries to trust where they contradict each other. */
export const GEOMETRY_SOURCES = ['sform', 'qform', 'pixdim'] as const;
export type GeometrySource = (typeof GEOMETRY_SOURCES)[number];

/** The NIfTI qform (RAS, 3 rows of 4): quaternion b, c, d, the offsets, qfac in pixdim[0]. */
function qformMatrix(dv: DataView, le: boolean, pixdim: number[]): number[][] {
  const [b, c, d] = [256, 260, 264].map((o) => dv.getFloat32(o, le)) as [number, number, number];
  const a = Math.sqrt(Math.max(0, 1 - b * b - c * c - d * d));
  const qfac = dv.getFloat32(76, le) < 0 ? -1 : 1;
  const R = [
    [a * a + b * b - c * c - d * d, 2 * (b * c - a * d), 2 * (b * d + a * c)],
    [2 * (b * c + a * d), a * a + c * c - b * b - d * d, 2 * (c * d - a * b)],
    [2 * (b * d - a * c), 2 * (c * d + a * b), a * a + d * d - c * c - b * b],
  ];
  const sc = [Math.abs(pixdim[0]!), Math.abs(pixdim[1]!), qfac * Math.abs(pixdim[2]!)];
  const off = [268, 272, 276].map((o) => dv.getFloat32(o, le));
  return R.map((r, i) => [r[0]! * sc[0]!, r[1]! * sc[1]!, r[2]! * sc[2]!, off[i]!]);
}

/** What a file is for: an image (MR, ultrasound) or a label map. */
export type Purpose = 'image' | 'labels';

/** Text header up to the first empty line (NRRD) or ElementDataFile (MetaImage). */
const latin1 = (b: Uint8Array) => new TextDecoder('latin1').decode(b);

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
  const target = rel ? await dataFile(file, rel) : file;
  const skip = rel ? 0 : bytes;
  const declared = size.reduce((a, b) => a * b, 1) * bpv;
  const available =
    enc === 'raw'
      ? target.blob.size - skip
      : (await decompress(target, { skip, cap: declared })).length;
  return {
    format: 'nrrd',
    size: size as Header['size'],
    spacing: spacing as Header['spacing'],
    direction,
    bytesPerVoxel: bpv,
    declaredBytes: declared,
    availableBytes: available,
    ...(rel ? { detached: { data: target, lines } } : {}),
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
  const target = local ? file : await dataFile(file, df);
  const declared = size.reduce((a, b) => a * b, 1) * bpv;
  const skip = local ? bytes : 0;
  let available: number;
  if (compressed)
    available = (await decompress(target, { skip, zlib: true, cap: declared })).length;
  else available = target.blob.size - skip;
  return {
    format: 'meta',
    size: size as Header['size'],
    spacing: spacing as Header['spacing'],
    direction,
    bytesPerVoxel: bpv,
    declaredBytes: declared,
    availableBytes: available,
    ...(local ? {} : { detached: { data: target, lines } }),
    warnings: [],
  };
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
    image = await itk.readImage(itk.readsDetachedData ? file : attached(file, h), h.format);
  } catch (e) {
    throw new ImportError(
      'read',
      file.name,
      `image-io could not read it (${String((e as Error).message ?? e).slice(0, 200)})`,
    );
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
