/**
 * Float64 CPU reference of shaders/volume.frag.glsl: same ray–box intersection, crop and clip
 * planes, sample positions (and jitter hash), trilinear sampling (clamp to edge), per-channel
 * LUT lookup with linear filtering, fusion, Phong shading from central differences, opacity
 * correction and front-to-back compositing with early termination. Empty-space skipping is not
 * modelled: by construction it must not change the image, and the tests hold the GPU to that.
 * It is the oracle for the GPU image tests and the accuracy-versus-time tables.
 */
import { transformDirection, transformPoint, type Mat4 } from '../math/mat4.ts';
import { type Vec3 } from '../math/vec3.ts';
import type { VolumeParams } from './volumeParams.ts';
import {
  GRID_ORDER,
  channelMacro,
  FULL_MR_GRID,
  LUT_ROW,
  MR_GRID_CHANNELS,
  type ChannelId,
  type MrGridLayout,
} from '../schema/channels.ts';
import { dimensionsFromArray, occluderSdfFromDims } from '../occluder/sdf.ts';
import { gradientVolume } from './gradientVolume.ts';

export type Dims = readonly [number, number, number];

export interface ReferenceScene {
  width: number;
  height: number;
  /** Inverse of projection · view, row-major. */
  invViewProj: Mat4;
  cameraPosition: Vec3;
  /** MR world → MR texture. */
  worldToTex: Mat4;
  mrDims: Dims;
  /** Texels (packMrGrid, in params.mrLayout) of phase k and, with interpolation, k + 1. */
  mr0: Uint8Array;
  mr1?: Uint8Array;
  phaseFrac?: number;
  worldToUsTex?: Mat4;
  usDims?: Dims;
  us0?: Uint8Array;
  us1?: Uint8Array;
  usFrac?: number;
  /** One row of 256 RGBA8 entries per channel, at its LUT_ROW. */
  lut: Uint8Array;
  params: VolumeParams;
  refStepMm: number;
  background: Vec3;
  /** Radians one pixel subtends (the occluder's hit threshold follows the pixel footprint). */
  pixelAngle?: number;
}

/** The occluder's world SDF from the shader's uniforms (same numbers the GPU gets). */
export function occluderFromUniforms(o: VolumeParams['uniforms']['occluder']): (p: Vec3) => number {
  const dims = dimensionsFromArray(o.uOccDims);
  const m = o.uOccInvRot;
  const phi = Math.max(o.uOccScale, 1e-3);
  const cable = o.uOccCable > 0.5;
  return (p) => {
    const x = p[0] - o.uOccPos[0],
      y = p[1] - o.uOccPos[1],
      z = p[2] - o.uOccPos[2];
    const l: [number, number, number] = [
      (m[0]! * x + m[1]! * y + m[2]! * z) / phi,
      (m[3]! * x + m[4]! * y + m[5]! * z) / phi,
      (m[6]! * x + m[7]! * y + m[8]! * z) / phi,
    ];
    return phi * occluderSdfFromDims(l, dims, cable);
  };
}

/** The shader's raymarchOccluder: bounding sphere, then sphere tracing; -1 when it misses. */
export function raymarchOccluderUniforms(
  o: VolumeParams['uniforms']['occluder'],
  sdf: (p: Vec3) => number,
  c: Vec3,
  d: Vec3,
  pixelAngle: number,
): number {
  const oc = [c[0] - o.uOccPos[0], c[1] - o.uOccPos[1], c[2] - o.uOccPos[2]];
  const b = oc[0]! * d[0] + oc[1]! * d[1] + oc[2]! * d[2];
  const disc = b * b - (oc[0]! ** 2 + oc[1]! ** 2 + oc[2]! ** 2 - o.uOccBound * o.uOccBound);
  if (disc < 0) return -1;
  const sq = Math.sqrt(disc);
  let t = Math.max(-b - sq, 0);
  const t1 = -b + sq;
  for (let i = 0; i < o.uOccMaxSteps; i++) {
    if (t > t1) break;
    const dist = sdf([c[0] + d[0] * t, c[1] + d[1] * t, c[2] + d[2] * t]);
    if (dist < Math.max(o.uOccEpsilon, 0.5 * t * pixelAngle)) return t;
    t += dist;
  }
  return -1;
}

/** Trilinear sample of component `c` of an interleaved uint8 volume, GL_LINEAR + CLAMP_TO_EDGE. */
export function sampleTrilinear(
  vol: Uint8Array | Float64Array,
  dims: Dims,
  p: Vec3,
  components = 1,
  c = 0,
): number {
  const [nx, ny, nz] = dims;
  const u = Math.min(Math.max(p[0] * nx - 0.5, 0), nx - 1);
  const v = Math.min(Math.max(p[1] * ny - 0.5, 0), ny - 1);
  const w = Math.min(Math.max(p[2] * nz - 0.5, 0), nz - 1);
  const i0 = Math.floor(u),
    j0 = Math.floor(v),
    k0 = Math.floor(w);
  const i1 = Math.min(i0 + 1, nx - 1),
    j1 = Math.min(j0 + 1, ny - 1),
    k1 = Math.min(k0 + 1, nz - 1);
  const fx = u - i0,
    fy = v - j0,
    fz = w - k0;
  const at = (i: number, j: number, k: number) => vol[((k * ny + j) * nx + i) * components + c]!;
  const c00 = at(i0, j0, k0) * (1 - fx) + at(i1, j0, k0) * fx;
  const c10 = at(i0, j1, k0) * (1 - fx) + at(i1, j1, k0) * fx;
  const c01 = at(i0, j0, k1) * (1 - fx) + at(i1, j0, k1) * fx;
  const c11 = at(i0, j1, k1) * (1 - fx) + at(i1, j1, k1) * fx;
  const c0 = c00 * (1 - fy) + c10 * fy;
  const c1 = c01 * (1 - fy) + c11 * fy;
  return (c0 * (1 - fz) + c1 * fz) / 255;
}

/** LUT lookup with linear filtering between entries, as the GPU samples the LUT texture. */
export function classify(lut: Uint8Array, row: number, value: number, out: number[]): void {
  const x = Math.min(Math.max(value, 0), 1) * 255;
  const i0 = Math.floor(x),
    i1 = Math.min(i0 + 1, 255),
    f = x - i0;
  const base = row * 256 * 4;
  for (let c = 0; c < 4; c++)
    out[c] = (lut[base + i0 * 4 + c]! * (1 - f) + lut[base + i1 * 4 + c]! * f) / 255;
}

/** Entry/exit distances of a ray with the box [lo, hi] (x > y when it misses), as intersectBox. */
export function intersectBox(
  o: Vec3,
  d: Vec3,
  lo: Vec3 = [0, 0, 0],
  hi: Vec3 = [1, 1, 1],
): [number, number] {
  let tMin = -Infinity,
    tMax = Infinity;
  for (let a = 0; a < 3; a++) {
    const dir = Math.abs(d[a]!) < 1e-30 ? 1e-30 : d[a]!;
    const t0 = (lo[a]! - o[a]!) / dir,
      t1 = (hi[a]! - o[a]!) / dir;
    tMin = Math.max(tMin, Math.min(t0, t1));
    tMax = Math.min(tMax, Math.max(t0, t1));
  }
  return [tMin, tMax];
}

/** The jitter hash of the shader, in uint32 arithmetic. */
export function jitterOffset(px: number, py: number, seed: number): number {
  let h =
    (Math.imul(px, 1664525) + Math.imul(py, 22695477) + Math.imul(seed, 2654435761 | 0)) >>> 0;
  h = (h ^ (h >>> 16)) >>> 0;
  h = Math.imul(h, 0x7feb352d) >>> 0;
  h = (h ^ (h >>> 15)) >>> 0;
  h = Math.imul(h, 0x846ca68b) >>> 0;
  h = (h ^ (h >>> 16)) >>> 0;
  return (h >>> 8) / 16777216;
}

function unproject(inv: Mat4, x: number, y: number, z: number): [number, number, number] {
  const X = inv[0]! * x + inv[1]! * y + inv[2]! * z + inv[3]!;
  const Y = inv[4]! * x + inv[5]! * y + inv[6]! * z + inv[7]!;
  const Z = inv[8]! * x + inv[9]! * y + inv[10]! * z + inv[11]!;
  const W = inv[12]! * x + inv[13]! * y + inv[14]! * z + inv[15]!;
  return [X / W, Y / W, Z / W];
}

/** Colour of one pixel (x, y from the bottom-left, GL convention), RGBA in [0, 1]. */
export function renderPixel(
  s: ReferenceScene,
  x: number,
  y: number,
  surface?: { alpha: number; t: number; dir?: Vec3; final?: number },
): [number, number, number, number] {
  const { defines: D, uniforms: U } = s.params;
  const has = (k: string) => k in D;
  const mrGrid = MR_GRID_CHANNELS.some((id) => has(channelMacro('CH', id)));
  const interp = has('USE_TEMPORAL_INTERP');
  const far = unproject(
    s.invViewProj,
    ((x + 0.5) / s.width) * 2 - 1,
    ((y + 0.5) / s.height) * 2 - 1,
    1,
  );
  const c = s.cameraPosition;
  const len = Math.hypot(far[0] - c[0], far[1] - c[1], far[2] - c[2]);
  const dw: Vec3 = [(far[0] - c[0]) / len, (far[1] - c[1]) / len, (far[2] - c[2]) / len];
  const o = transformPoint(s.worldToTex, c);
  const d = transformDirection(s.worldToTex, dw);
  const uo = s.worldToUsTex ? transformPoint(s.worldToUsTex, c) : [0, 0, 0];
  const ud = s.worldToUsTex ? transformDirection(s.worldToUsTex, dw) : [0, 0, 0];
  let [tNear, tFar] = intersectBox(
    o,
    d,
    U.uCropMin.map((v) => Math.max(v, 0)) as unknown as Vec3,
    U.uCropMax.map((v) => Math.min(v, 1)) as unknown as Vec3,
  );
  for (const pl of U.uClipPlanes) {
    const f0 = pl[0] * c[0] + pl[1] * c[1] + pl[2] * c[2] + pl[3];
    const fd = pl[0] * dw[0] + pl[1] * dw[1] + pl[2] * dw[2];
    if (Math.abs(fd) < 1e-12) {
      if (f0 < 0) [tNear, tFar] = [1, 0];
    } else if (fd > 0) tNear = Math.max(tNear, -f0 / fd);
    else tFar = Math.min(tFar, -f0 / fd);
  }
  tNear = Math.max(tNear, 0);
  let tHit = -1;
  const occ = U.occluder;
  const occSdf = has('USE_OCCLUDER') ? occluderFromUniforms(occ) : null;
  if (occSdf) {
    tHit = raymarchOccluderUniforms(occ, occSdf, c, dw, s.pixelAngle ?? 0);
    if (tHit >= 0 && occ.uOccOpacity >= 1) tFar = Math.min(tFar, tHit);
  }
  let surfaceDone = tHit < 0;
  const compositeSurface = () => {
    const p: Vec3 = [c[0] + dw[0] * tHit, c[1] + dw[1] * tHit, c[2] + dw[2] * tHit];
    const h = 1e-3;
    const f = occSdf!;
    const gx = f([p[0] + h, p[1], p[2]]) - f([p[0] - h, p[1], p[2]]);
    const gy = f([p[0], p[1] + h, p[2]]) - f([p[0], p[1] - h, p[2]]);
    const gz = f([p[0], p[1], p[2] + h]) - f([p[0], p[1], p[2] - h]);
    const l = Math.hypot(gx, gy, gz);
    const n = l > 1e-12 ? [gx / l, gy / l, gz / l] : [0, 0, 1];
    const ndl = Math.abs(n[0]! * dw[0] + n[1]! * dw[1] + n[2]! * dw[2]);
    const spec = 0.35 * Math.pow(Math.max(2 * ndl * ndl - 1, 0), 40);
    const k = occ.uOccBrightness * (0.3 + 0.7 * ndl);
    const w = (1 - a) * occ.uOccOpacity;
    r += w * (occ.uOccColor[0] * k + spec);
    g += w * (occ.uOccColor[1] * k + spec);
    b += w * (occ.uOccColor[2] * k + spec);
    a += w;
    surfaceDone = true;
  };
  const offset = has('USE_JITTER') ? jitterOffset(x, y, U.uJitterSeed) : 0.5;
  const frac = s.phaseFrac ?? 0,
    ufrac = s.usFrac ?? 0;
  const layout = s.params.mrLayout;
  const stride = layout.components;
  const mr = (p: Vec3, comp: number, phase0Only = false) => {
    const a = sampleTrilinear(s.mr0, s.mrDims, p, stride, comp);
    return interp && !phase0Only
      ? a + (sampleTrilinear(s.mr1!, s.mrDims, p, stride, comp) - a) * frac
      : a;
  };
  const mrTexel = layout.texel.mr ?? 0; // the shading gradient's channel
  const pre =
    mrGrid && has('USE_SHADING') && has('USE_GRADIENT_TEXTURE')
      ? gradientVolume(s.mr0, s.mrDims, stride, mrTexel)
      : null;
  const us = (q: Vec3) => {
    if (q.some((v) => v < 0 || v > 1)) return 0;
    const a = sampleTrilinear(s.us0!, s.usDims!, q);
    return interp ? a + (sampleTrilinear(s.us1!, s.usDims!, q) - a) * ufrac : a;
  };
  const lutOut = [0, 0, 0, 0];
  const exponent = U.uStepMm / s.refStepMm;
  const [ka, kd, ks, shin] = U.uPhong;
  let r = 0,
    g = 0,
    b = 0,
    a = 0;
  if (tNear < tFar) {
    for (let i = 0; i < U.uMaxSteps; i++) {
      const t = tNear + (i + offset) * U.uStepMm;
      if (t >= tFar) break;
      if (!surfaceDone && t >= tHit) compositeSurface();
      const p: Vec3 = [o[0] + d[0] * t, o[1] + d[1] * t, o[2] + d[2] * t];
      const q: Vec3 = [uo[0]! + ud[0]! * t, uo[1]! + ud[1]! * t, uo[2]! + ud[2]! * t];
      let sr = 0,
        sg = 0,
        sb = 0,
        wSum = 0;
      const fuse = (value: number, id: ChannelId) => {
        const row = LUT_ROW[id];
        classify(s.lut, row, value, lutOut);
        const w = U.uBlend[row]! * lutOut[3]!;
        const k = U.uBrightness[row]!;
        sr += w * k * lutOut[0]!;
        sg += w * k * lutOut[1]!;
        sb += w * k * lutOut[2]!;
        wSum += w;
      };
      // In the shader's order: the MR grid's channels by texel component, then the ultrasound.
      for (const c of GRID_ORDER)
        if (has(channelMacro('CH', c.id)))
          fuse(c.grid === 'mr' ? mr(p, layout.texel[c.id] ?? 0) : us(q), c.id);
      const alpha = Math.min(wSum, 1);
      let cr = wSum > 0 ? sr / wSum : 0,
        cg = wSum > 0 ? sg / wSum : 0,
        cb = wSum > 0 ? sb / wSum : 0;
      if (has('USE_SHADING') && alpha >= U.uShadeMinAlpha) {
        const dims = mrGrid ? s.mrDims : s.usDims!;
        const h = [1 / dims[0], 1 / dims[1], 1 / dims[2]];
        const f = mrGrid ? (pp: Vec3) => mr(pp, mrTexel, true) : us;
        const base = mrGrid ? p : q;
        const forward = has('USE_FORWARD_GRADIENT');
        const c0 = forward ? f(base) : 0;
        const gt = [0, 1, 2].map((ax) => {
          if (pre) return (sampleTrilinear(pre, s.mrDims, base, 3, ax) * 255) / (2 * h[ax]!);
          const plus = [...base] as [number, number, number],
            minus = [...base] as [number, number, number];
          plus[ax]! += h[ax]!;
          minus[ax]! -= h[ax]!;
          return forward ? (f(plus) - c0) / h[ax]! : (f(plus) - f(minus)) / (2 * h[ax]!);
        });
        const m = mrGrid ? s.worldToTex : s.worldToUsTex!;
        // transpose(J) · gradTex, J = the 3×3 block of world→texture.
        const gw = [0, 1, 2].map(
          (col) => m[col]! * gt[0]! + m[4 + col]! * gt[1]! + m[8 + col]! * gt[2]!,
        );
        const gl = Math.hypot(gw[0]!, gw[1]!, gw[2]!);
        if (!(gl > 1e-8)) {
          cr *= ka + kd;
          cg *= ka + kd;
          cb *= ka + kd;
        } else {
          const ndl = Math.abs(-(gw[0]! * dw[0] + gw[1]! * dw[1] + gw[2]! * dw[2]) / gl);
          const spec = ks * Math.pow(Math.max(2 * ndl * ndl - 1, 0), shin);
          const lit = ka + kd * ndl;
          cr = cr * lit + spec;
          cg = cg * lit + spec;
          cb = cb * lit + spec;
        }
      }
      const ca = 1 - Math.pow(1 - Math.min(1, Math.max(0, alpha)), exponent);
      const w = (1 - a) * ca;
      r += w * cr;
      g += w * cg;
      b += w * cb;
      a += w;
      if (surface && surface.t < 0 && a >= surface.alpha) {
        surface.t = t;
        surface.dir = dw;
      }
      if (a >= U.uEarlyStop) break;
    }
  }
  if (surface) surface.final = a;
  if (!surfaceDone && a < U.uEarlyStop) compositeSurface();
  return [
    r + (1 - a) * s.background[0],
    g + (1 - a) * s.background[1],
    b + (1 - a) * s.background[2],
    1,
  ];
}

/** Whole image, rows from the bottom (as gl.readPixels returns them), RGBA8. */
export function renderReference(s: ReferenceScene): Uint8Array {
  return renderReferenceRows(s, 0, 1);
}

/**
 * Rows `first`, `first + step`, … of the whole image, packed in that order: one share of the
 * image when several threads draw it (every pixel is independent of the others).
 */
export function renderReferenceRows(s: ReferenceScene, first: number, step: number): Uint8Array {
  const rows = Math.max(0, Math.ceil((s.height - first) / step));
  const out = new Uint8Array(rows * s.width * 4);
  for (let i = 0, y = first; y < s.height; i++, y += step)
    for (let x = 0; x < s.width; x++) {
      const px = renderPixel(s, x, y);
      for (let c = 0; c < 4; c++)
        out[(i * s.width + x) * 4 + c] = Math.round(Math.min(1, Math.max(0, px[c]!)) * 255);
    }
  return out;
}

/**
 * Interleave the MR grid's channels of one phase into texels of `layout` (one fetch per sample),
 * each at its component; a channel the layout has and the input lacks packs as zero. MR alone is
 * its own bytes (no copy).
 */
export function packMrGrid(
  channels: Partial<Record<ChannelId, Uint8Array>>,
  layout: MrGridLayout = FULL_MR_GRID,
): Uint8Array {
  const n = channels.mr?.length;
  if (n === undefined) throw new Error('the MR grid needs its MR intensity channel');
  if (layout.components === 1) return channels.mr!;
  const k = layout.components;
  const out = new Uint8Array(n * k);
  for (const id of MR_GRID_CHANNELS) {
    const d = channels[id];
    const c = layout.texel[id];
    if (!d || c === undefined) continue;
    if (d.length !== n) throw new Error('MR-grid channels differ in size');
    for (let i = 0, j = c; i < n; i++, j += k) out[j] = d[i]!;
  }
  return out;
}
