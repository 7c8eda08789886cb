/**
 * Counts bytes handed to the GPU as texture data by wrapping the WebGL2 upload entry points.
 * The benchmark's "bytes uploaded during playback" is this counter, not an estimate.
 */
const BYTES: Record<number, number> = { 0x1903: 1, 0x8d94: 1, 0x8227: 2, 0x1907: 3, 0x1908: 4 }; // RED, RED_INTEGER, RG, RGB, RGBA (8-bit)

export interface UploadCounter {
  readonly bytes: number;
  readonly calls: number;
}

export function instrumentUploads(gl: WebGL2RenderingContext): UploadCounter {
  const state = { bytes: 0, calls: 0 };
  const add = (w: number, h: number, d: number, format: number) => {
    state.calls++;
    state.bytes += w * h * d * (BYTES[format] ?? 4);
  };
  const sub3 = gl.texSubImage3D.bind(gl) as (...a: unknown[]) => void;
  gl.texSubImage3D = ((...a: unknown[]) => {
    add(a[5] as number, a[6] as number, a[7] as number, a[8] as number);
    sub3(...a);
  }) as typeof gl.texSubImage3D;
  const img3 = gl.texImage3D.bind(gl) as (...a: unknown[]) => void;
  gl.texImage3D = ((...a: unknown[]) => {
    if (a[9] !== null && a[9] !== undefined)
      add(a[3] as number, a[4] as number, a[5] as number, a[7] as number);
    img3(...a);
  }) as typeof gl.texImage3D;
  const sub2 = gl.texSubImage2D.bind(gl) as (...a: unknown[]) => void;
  gl.texSubImage2D = ((...a: unknown[]) => {
    if (typeof a[4] === 'number' && typeof a[5] === 'number') add(a[4], a[5], 1, a[6] as number);
    sub2(...a);
  }) as typeof gl.texSubImage2D;
  const img2 = gl.texImage2D.bind(gl) as (...a: unknown[]) => void;
  gl.texImage2D = ((...a: unknown[]) => {
    if (a.length >= 9 && a[8] !== null && typeof a[3] === 'number')
      add(a[3], a[4] as number, 1, a[6] as number);
    img2(...a);
  }) as typeof gl.texImage2D;
  return state;
}
