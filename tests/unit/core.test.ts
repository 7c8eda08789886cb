import { describe, expect, it } from 'vitest';
import { createHash } from 'node:crypto';
import { sha256Hex, sha256Pure } from '../../app/shared/study/sha256.ts';
import { invertAffine, multiply, identity, rigid } from '../../app/shared/math/mat4.ts';
import { annotateShaderLog, resolveIncludes } from '../../app/shared/render/shaderInclude.ts';
import {
  packMrGrid,
  renderPixel,
  renderReference,
  sampleTrilinear,
  type ReferenceScene,
} from '../../app/shared/render/cpuRaycast.ts';
import { autoMrTable, buildLut } from '../../app/shared/render/lut.ts';
import {
  CHANNEL_IDS,
  LUT_ROW,
  LUT_ROWS,
  MR_GRID_CHANNELS,
  TEXEL,
} from '../../app/shared/schema/channels.ts';
import { defaultVolumeConfig, volumeMaterialParams } from '../../app/shared/render/volumeParams.ts';

describe('sha256', () => {
  it('the pure fallback equals node:crypto and WebCrypto at block-boundary sizes', async () => {
    for (const n of [0, 1, 55, 56, 63, 64, 65, 1000, 100_003]) {
      const data = Uint8Array.from({ length: n }, (_, i) => (i * 31 + 7) & 255);
      const want = createHash('sha256').update(data).digest('hex');
      expect(Buffer.from(sha256Pure(data)).toString('hex')).toBe(want);
      expect(await sha256Hex(data)).toBe(want);
    }
  });
});

describe('mat4', () => {
  it('inverts rigid and scaled affine matrices', () => {
    const m = multiply(
      rigid(0.3, -0.2, 1.1, [5, -7, 300]),
      [1.48, 0, 0, 1, 0, 1.48, 0, 2, 0, 0, 10, 3, 0, 0, 0, 1],
    );
    const p = multiply(m, invertAffine(m));
    p.forEach((v, i) => expect(v).toBeCloseTo(identity()[i]!, 12));
  });
  it('refuses singular and non-affine matrices', () => {
    expect(() => invertAffine([1, 0, 0, 0, 0, 0, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1])).toThrow(
      'singular',
    );
    expect(() => invertAffine([1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 1, 1])).toThrow(
      'not affine',
    );
  });
});

describe('shader include resolver', () => {
  const chunks = {
    a_pars: 'float a;\nfloat b;',
    nested: '#include <a_pars>\nint n;',
    loop: '#include <loop>',
  };
  it('inlines chunks with #line directives that name the chunk', () => {
    const r = resolveIncludes('main.glsl', 'void f();\n#include <nested>\nvoid g();', chunks);
    expect(r.sources).toEqual(['main.glsl', 'nested', 'a_pars']);
    expect(r.code).toBe(
      [
        '#line 1 0',
        'void f();',
        '#line 1 1',
        '#line 1 2',
        'float a;',
        'float b;',
        '#line 2 1',
        'int n;',
        '#line 3 0',
        'void g();',
      ].join('\n'),
    );
    expect(annotateShaderLog('ERROR: 2:1: undeclared', r.sources)).toBe(
      'ERROR: a_pars:1: undeclared',
    );
  });
  it('reports unknown and recursive chunks', () => {
    expect(() => resolveIncludes('m', '#include <nope>', chunks)).toThrow(
      'm:1: unknown shader chunk <nope>',
    );
    expect(() => resolveIncludes('m', '#include <loop>', chunks)).toThrow('includes itself');
  });
});

describe('CPU reference ray integral', () => {
  // A 4×4×4 volume filling a 40 mm cube at the origin (10 mm voxels), seen from +z.
  const dims = [4, 4, 4] as const;
  const worldToTex = [1 / 40, 0, 0, 0.5, 0, 1 / 40, 0, 0.5, 0, 0, 1 / 40, 0.5, 0, 0, 0, 1];
  const orthoLike = (camZ: number): Pick<ReferenceScene, 'invViewProj' | 'cameraPosition'> => {
    // Perspective camera at (0, 0, camZ) looking down −z, 2·atan(0.5) field of view, aspect 1.
    const n = 1,
      f = 1000;
    const proj = [
      1 / 0.5,
      0,
      0,
      0,
      0,
      1 / 0.5,
      0,
      0,
      0,
      0,
      -(f + n) / (f - n),
      (-2 * f * n) / (f - n),
      0,
      0,
      -1,
      0,
    ];
    const view = [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, -camZ, 0, 0, 0, 1];
    return {
      invViewProj: invertAffineProjective(multiply(proj, view)),
      cameraPosition: [0, 0, camZ],
    };
  };
  /** MR channel only (no shading, no skipping); the volume's MR values in the R component. */
  const base = (volume: Uint8Array, lut: Uint8Array, camZ = 200): ReferenceScene => {
    const config = defaultVolumeConfig();
    for (const id of ['us', 'laa', 'myo', 'rav'] as const) config.channels[id].visible = false;
    config.shading = false;
    config.skipping = false;
    config.stepMm = 0.5;
    config.maxSteps = 4096;
    const rows = new Uint8Array(5 * 256 * 4);
    rows.set(lut, 0);
    const mr0 = new Uint8Array(volume.length * 4);
    volume.forEach((v, i) => (mr0[i * 4] = v));
    return {
      width: 9,
      height: 9,
      ...orthoLike(camZ),
      worldToTex,
      mrDims: dims,
      mr0,
      lut: rows,
      params: volumeMaterialParams(config, { hasUltrasound: false }),
      refStepMm: 1,
      background: [0, 0, 0],
    };
  };

  it('a uniform volume integrates to the closed form 1 − (1 − α)^(L / ref)', () => {
    const lut = buildLut([
      { x: 0, r: 1, g: 1, b: 1, a: 0.02 },
      { x: 1, r: 1, g: 1, b: 1, a: 0.02 },
    ]);
    const p = base(new Uint8Array(64).fill(200), lut);
    const [r] = renderPixel(p, 4, 4); // the centre ray crosses 40 mm
    const alpha = lut[3]! / 255;
    expect(r).toBeCloseTo(1 - (1 - alpha) ** 40, 6);
  });

  it('reads each MR-grid channel at its table texel component and LUT row, nowhere else', () => {
    // One opaque white row, one value: a channel shows only if the twin reads it where the
    // channel table says (texel component TEXEL[id], LUT row LUT_ROW[id]).
    const white = buildLut([
      { x: 0, r: 1, g: 1, b: 1, a: 0.5 },
      { x: 1, r: 1, g: 1, b: 1, a: 0.5 },
    ]);
    for (const id of MR_GRID_CHANNELS) {
      for (const other of MR_GRID_CHANNELS) {
        const p = base(new Uint8Array(64), white);
        p.mr0 = packMrGrid({
          mr: new Uint8Array(64),
          [id]: new Uint8Array(64).fill(255),
        });
        expect(p.mr0[TEXEL[id]]).toBe(255);
        p.lut = new Uint8Array(LUT_ROWS * 256 * 4);
        p.lut.set(white, LUT_ROW[id] * 256 * 4);
        const config = defaultVolumeConfig();
        config.shading = config.skipping = false;
        for (const c of CHANNEL_IDS) config.channels[c].visible = c === other;
        config.channels[other].blend = 1;
        p.params = volumeMaterialParams(config, { hasUltrasound: false });
        const [r] = renderPixel(p, 4, 4);
        if (id === other) expect(r, `${id} read as itself`).toBeGreaterThan(0.9);
        else expect(r, `${other} must not see ${id}'s data or row`).toBe(0);
      }
    }
  });

  it('trilinear sampling reproduces a linear ramp exactly and clamps at the edges', () => {
    const vol = new Uint8Array(64);
    for (let k = 0; k < 4; k++)
      for (let j = 0; j < 4; j++) for (let i = 0; i < 4; i++) vol[(k * 4 + j) * 4 + i] = i * 80;
    expect(sampleTrilinear(vol, dims, [0.5, 0.5, 0.5])).toBeCloseTo(120 / 255, 12);
    expect(sampleTrilinear(vol, dims, [-5, 0.5, 0.5])).toBe(0);
    expect(sampleTrilinear(vol, dims, [7, 0.5, 0.5])).toBeCloseTo(240 / 255, 12);
  });

  it('stays finite for the camera inside the volume and for rays that miss', () => {
    const lut = buildLut([
      { x: 0, r: 0, g: 0, b: 0, a: 0 },
      { x: 1, r: 1, g: 0.5, b: 0.2, a: 1 },
    ]);
    const vol = Uint8Array.from({ length: 64 }, (_, i) => (i * 37) & 255);
    for (const camZ of [0, 5, 200, 1e5]) {
      const img = renderReference(base(vol, lut, camZ));
      expect(img.every((v) => Number.isFinite(v))).toBe(true);
    }
    const far = renderPixel({ ...base(vol, lut), background: [0.1, 0.2, 0.3] }, 0, 0);
    expect(far).toEqual([0.1, 0.2, 0.3, 1]); // the corner ray misses the cube
  });
});

/** General 4×4 inverse (for projection matrices) by Gauss–Jordan elimination. */
function invertAffineProjective(m: number[]): number[] {
  const a = m.map((v) => v);
  const inv = identity();
  for (let c = 0; c < 4; c++) {
    let p = c;
    for (let r = c + 1; r < 4; r++) if (Math.abs(a[r * 4 + c]!) > Math.abs(a[p * 4 + c]!)) p = r;
    for (let k = 0; k < 4; k++) {
      [a[c * 4 + k], a[p * 4 + k]] = [a[p * 4 + k]!, a[c * 4 + k]!];
      [inv[c * 4 + k], inv[p * 4 + k]] = [inv[p * 4 + k]!, inv[c * 4 + k]!];
    }
    const d = a[c * 4 + c]!;
    for (let k = 0; k < 4; k++) {
      a[c * 4 + k]! /= d;
      inv[c * 4 + k]! /= d;
    }
    for (let r = 0; r < 4; r++) {
      if (r === c) continue;
      const f = a[r * 4 + c]!;
      for (let k = 0; k < 4; k++) {
        a[r * 4 + k]! -= f * a[c * 4 + k]!;
        inv[r * 4 + k]! -= f * inv[c * 4 + k]!;
      }
    }
  }
  return inv;
}

describe('the MR table of a study without masks', () => {
  it('opens on the bright blood pool its histogram shows, and keeps the rest clear', () => {
    // A cine field of view: 60 % background, 28 % tissue around 100, 12 % blood around 220.
    const h = new Uint32Array(256);
    for (let i = 0; i < 6000; i++) h[i % 8]!++;
    for (let i = 0; i < 2800; i++) h[90 + (i % 20)]!++;
    for (let i = 0; i < 1200; i++) h[210 + (i % 20)]!++;
    const pts = autoMrTable(h)!;
    const lut = buildLut(pts);
    const alpha = (v: number) => lut[4 * v + 3]!;
    expect(alpha(100)).toBe(0); // tissue clear
    expect(alpha(5)).toBe(0); // background clear
    expect(alpha(229)).toBeGreaterThan(20); // blood visible
    expect(pts[1]!.x * 255).toBeGreaterThan(105);
    expect(pts[1]!.x * 255).toBeLessThanOrEqual(220);
    expect(autoMrTable(new Uint32Array(256))).toBeNull();
  });
});
