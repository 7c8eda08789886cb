/**
 * A NIfTI-1 file (single .nii, little endian) of uint8 volumes: the peer benchmark hands NiiVue
 * the demo's MR phases as one 4D image. World: the grid's voxel→world affine taken from LPS (the
 * study's frame) to NIfTI's RAS as sform; no qform.
 */
export function nifti4d(
  dims: readonly [number, number, number],
  spacing: readonly [number, number, number],
  voxelToWorldLps: readonly number[],
  frames: Uint8Array[],
): Uint8Array {
  const header = new ArrayBuffer(352);
  const v = new DataView(header);
  v.setInt32(0, 348, true); // sizeof_hdr
  const dim = [4, dims[0], dims[1], dims[2], frames.length, 1, 1, 1];
  dim.forEach((d, i) => v.setInt16(40 + 2 * i, d, true));
  v.setInt16(70, 2, true); // datatype: DT_UINT8
  v.setInt16(72, 8, true); // bitpix
  const pixdim = [1, spacing[0], spacing[1], spacing[2], 1, 0, 0, 0];
  pixdim.forEach((p, i) => v.setFloat32(76 + 4 * i, p, true));
  v.setFloat32(108, 352, true); // vox_offset
  v.setFloat32(112, 1, true); // scl_slope
  v.setFloat32(116, 0, true); // scl_inter
  v.setUint8(123, 2 | 8); // xyzt_units: mm, s
  v.setFloat32(124, 255, true); // cal_max
  v.setFloat32(128, 0, true); // cal_min
  v.setInt16(252, 0, true); // qform_code
  v.setInt16(254, 1, true); // sform_code: scanner
  const m = voxelToWorldLps;
  for (let r = 0; r < 3; r++)
    for (let c = 0; c < 4; c++)
      v.setFloat32(280 + 16 * r + 4 * c, (r < 2 ? -1 : 1) * m[4 * r + c]!, true);
  new Uint8Array(header, 344, 4).set([0x6e, 0x2b, 0x31, 0]); // "n+1\0"
  const n = dims[0] * dims[1] * dims[2];
  const out = new Uint8Array(352 + n * frames.length);
  out.set(new Uint8Array(header), 0);
  frames.forEach((f, t) => {
    if (f.length !== n) throw new Error(`frame ${t} has ${f.length} voxels, not ${n}`);
    out.set(f, 352 + t * n);
  });
  return out;
}
