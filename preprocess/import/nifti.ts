/**
 * The NIfTI-1 header (.nii, .nii.gz), checked before any voxel is read: dimension and voxel
 * caps, the datatype, intents whose extra dimension is not time, pixdim against the sform (a
 * contradiction refused unless `--geometry` says which to trust), a sheared sform refused by its
 * angle, no orientation warned, float voxels scanned for NaN on the way (a reader would make
 * them 0), and a 4D file's time step (pixdim[4] in xyzt_units) kept for the heart rate. Every
 * refusal is an ImportError naming the file and the field.
 */
import { decompress, head, type ImportFile } from './io.ts';
import { checkGeometry, ImportError } from './volume.ts';
import { latin1, MAX_FRAMES, type Header } from './header.ts';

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
/** NIfTI xyzt_units' time codes that are a time (the rest leave a step's unit unknown). */
const TIME_UNITS: Record<number, 's' | 'ms' | 'us'> = { 8: 's', 16: 'ms', 24: 'us' };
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

export async function niftiHeader(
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
  // The frames' step, pixdim[4], in xyzt_units' time unit (bits 0x38: 8 s, 16 ms, 24 µs; 0 and
  // the non-time codes Hz, ppm, rad/s leave it unknown).
  const dt = f32(92);
  const frameStep =
    dims[3]! > 1 && Number.isFinite(dt) && dt > 0
      ? { value: dt, unit: TIME_UNITS[h[123]! & 0x38] ?? null, field: 'pixdim[4]' }
      : undefined;
  return {
    ...(frameStep && { frameStep }),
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

export const TWO_FILE_NIFTI =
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
