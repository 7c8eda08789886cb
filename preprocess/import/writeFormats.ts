/**
 * Minimal writers for NIfTI-1 and MetaImage, so the phantom can be handed to the importer as a
 * scanner would (tests, the import benchmark, `npm run phantom -- --export-inputs`). float32 or
 * uint8 voxels; the sform and the MetaImage TransformMatrix carry the full voxel→world affine, a
 * 4D NIfTI its time step.
 */
import { writeFileSync } from 'node:fs';
import { gzipSync } from 'node:zlib';
import type { Volume } from './volume.ts';

/**
 * Volumes are in ITK's LPS world; NIfTI's sform is RAS, so its first two rows are negated.
 * `frameSeconds`, a 4D file's time step (pixdim[4], in seconds): a cine's R-R over its frames,
 * which the importer reads its heart rate from; 0 (unknown) where absent.
 */
export function writeNifti(
  file: string,
  frames: Volume[],
  type: 'float32' | 'uint8' = 'float32',
  frameSeconds = 0,
) {
  const v = frames[0]!;
  const h = Buffer.alloc(352);
  h.writeInt32LE(348, 0);
  const nd = frames.length > 1 ? 4 : 3;
  h.writeInt16LE(nd, 40);
  [v.dims[0], v.dims[1], v.dims[2], frames.length, 1, 1, 1].forEach((d, i) =>
    h.writeInt16LE(d, 42 + 2 * i),
  );
  h.writeInt16LE(type === 'float32' ? 16 : 2, 70);
  h.writeInt16LE(type === 'float32' ? 32 : 8, 72);
  h.writeFloatLE(1, 76);
  v.spacing.forEach((s, i) => h.writeFloatLE(s, 80 + 4 * i));
  h.writeFloatLE(frameSeconds, 92);
  h.writeFloatLE(352, 108);
  h.writeFloatLE(1, 112); // scl_slope
  h.writeUInt8(10 | 8, 123); // xyzt_units: mm, s
  h.writeInt16LE(0, 252); // qform_code
  h.writeInt16LE(1, 254); // sform_code: scanner
  const M = v.voxelToWorld;
  for (let r = 0; r < 3; r++)
    for (let c = 0; c < 4; c++)
      h.writeFloatLE((r < 2 ? -1 : 1) * M[r * 4 + c]!, 280 + 16 * r + 4 * c);
  h.write('n+1\0', 344, 'latin1');
  const per = v.data.length;
  const body = Buffer.alloc(per * frames.length * (type === 'float32' ? 4 : 1));
  frames.forEach((f, k) => {
    for (let i = 0; i < per; i++)
      if (type === 'float32') body.writeFloatLE(f.data[i]!, 4 * (k * per + i));
      else body[k * per + i] = Math.max(0, Math.min(255, Math.round(f.data[i]!)));
  });
  const all = Buffer.concat([h, body]);
  writeFileSync(file, file.endsWith('.gz') ? gzipSync(all, { level: 1 }) : all);
}

export function writeMeta(file: string, v: Volume, type: 'float32' | 'uint8' = 'uint8') {
  const M = v.voxelToWorld;
  const dir = [0, 1, 2].flatMap((c) => [0, 1, 2].map((r) => M[r * 4 + c]! / v.spacing[c]!));
  const header = [
    'ObjectType = Image',
    'NDims = 3',
    'BinaryData = True',
    'BinaryDataByteOrderMSB = False',
    'CompressedData = False',
    `TransformMatrix = ${dir.join(' ')}`,
    `Offset = ${M[3]} ${M[7]} ${M[11]}`,
    'CenterOfRotation = 0 0 0',
    `ElementSpacing = ${v.spacing.join(' ')}`,
    `DimSize = ${v.dims.join(' ')}`,
    `ElementType = ${type === 'float32' ? 'MET_FLOAT' : 'MET_UCHAR'}`,
    'ElementDataFile = LOCAL',
    '',
  ].join('\n');
  const body =
    type === 'float32'
      ? Buffer.from(v.data.buffer, v.data.byteOffset, v.data.byteLength)
      : Buffer.from(Uint8Array.from(v.data, (x) => Math.max(0, Math.min(255, Math.round(x)))));
  writeFileSync(file, Buffer.concat([Buffer.from(header, 'latin1'), body]));
}
