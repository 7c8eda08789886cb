/**
 * Texels packed to what the study has, resolution levels and the residency's per-volume decode
 * (the part its workers run): layouts, packing, the CPU twin reading a compact texel as it reads
 * the full one, occupancy ranges, coarser grids that keep the world box, and stored chunks
 * checked and inflated with the same refusals as the reader's.
 */
import { describe, expect, it } from 'vitest';
import * as THREE from 'three';
import {
  asFullMrGrid,
  FULL_MR_GRID,
  LUT_ROWS,
  MR_GRID_CHANNELS,
  TEXEL,
  mrGridLayout,
  type ChannelId,
} from '../../app/shared/schema/channels.ts';
import {
  packMrGrid,
  renderReference,
  type ReferenceScene,
} from '../../app/shared/render/cpuRaycast.ts';
import { defaultVolumeConfig, volumeMaterialParams } from '../../app/shared/render/volumeParams.ts';
import { buildLutRows } from '../../app/shared/render/lut.ts';
import { DEFAULT_LUTS, presetPoints } from '../../app/shared/schema/lutPresets.ts';
import { centeredGrid, createPhantom } from '../../app/shared/phantom/phantom.ts';
import { texToWorld, worldToTex } from '../../app/shared/render/volumeGeometry.ts';
import {
  blockDims,
  emptyRanges,
  foldMrGridRanges,
  foldUsRanges,
} from '../../app/shared/render/occupancy.ts';
import { chooseLevel, downsample, gridAtLevel, levelDims } from '../../app/shared/render/levels.ts';
import { decodePhase, mergeRanges } from '../../app/shared/render/phaseDecode.ts';
import { gzip } from '../../app/shared/study/codec.ts';
import { sha256Hex } from '../../app/shared/study/sha256.ts';
import { StudyError, type ChunkEntry } from '../../app/shared/study/schema.ts';

const GRID = centeredGrid([56, 40, 34], [4.5, 4.5, 4.5], [5, 8, 10]);
const N = GRID.dims[0] * GRID.dims[1] * GRID.dims[2];
const phantom = createPhantom({ mrPhases: 2, usPhases: 1, mrGrid: GRID });
const channels = Object.fromEntries(
  await Promise.all(MR_GRID_CHANNELS.map(async (id) => [id, await phantom.produce(id, 0)])),
) as Record<ChannelId, Uint8Array>;

describe('MR-grid layout', () => {
  it('one byte for MR alone, two for MR and one mask, else the table’s four', () => {
    expect(mrGridLayout(['mr', 'us'])).toEqual({ components: 1, texel: { mr: 0 } });
    expect(mrGridLayout(['mr', 'rav'])).toEqual({ components: 2, texel: { mr: 0, rav: 1 } });
    expect(mrGridLayout(['mr', 'laa', 'rav'])).toBe(FULL_MR_GRID);
    for (const id of MR_GRID_CHANNELS) expect(FULL_MR_GRID.texel[id]).toBe(TEXEL[id]);
    const p = volumeMaterialParams(defaultVolumeConfig(), {
      hasUltrasound: false,
      mrLayout: mrGridLayout(['mr', 'myo']),
    });
    // Only what the study has is switched on; the texel defines follow the layout.
    expect(Object.keys(p.defines).filter((k) => k.startsWith('CH_'))).toEqual(['CH_MR', 'CH_MYO']);
    expect(p.defines.TEXEL_MYO).toBe('1');
  });

  it('packs MR alone without a copy, and a compact texel expands to the full one', () => {
    const one = mrGridLayout(['mr']);
    expect(packMrGrid({ mr: channels.mr }, one)).toBe(channels.mr);
    const two = mrGridLayout(['mr', 'laa']);
    const packed = packMrGrid({ mr: channels.mr, laa: channels.laa }, two);
    expect(packed.length).toBe(2 * N);
    expect(asFullMrGrid(packed, two)).toEqual(packMrGrid({ mr: channels.mr, laa: channels.laa }));
    expect(asFullMrGrid(packed, FULL_MR_GRID)).toBe(packed);
  });

  it('the CPU twin renders a compact texel exactly as the full texel with the rest hidden', () => {
    const cam = new THREE.PerspectiveCamera(30, 1, 0.5, 3000);
    cam.position.set(60, -420, 120);
    cam.up.set(0, 0, 1);
    cam.lookAt(5, 8, 10);
    cam.updateMatrixWorld();
    const inv = new THREE.Matrix4()
      .multiplyMatrices(cam.projectionMatrix, cam.matrixWorldInverse)
      .invert()
      .transpose().elements;
    const lut = buildLutRows(
      Object.fromEntries(
        Object.entries(DEFAULT_LUTS).map(([id, name]) => [
          id,
          presetPoints(id as keyof typeof DEFAULT_LUTS, name),
        ]),
      ) as Parameters<typeof buildLutRows>[0],
    );
    expect(lut.length).toBe(LUT_ROWS * 256 * 4);
    for (const present of [['mr'], ['mr', 'laa']] as ChannelId[][]) {
      const layout = mrGridLayout(present);
      const config = defaultVolumeConfig();
      config.jitter = false;
      config.stepMm = 2;
      const scene = (mr0: Uint8Array, mrLayout = FULL_MR_GRID): ReferenceScene => ({
        width: 24,
        height: 24,
        invViewProj: Array.from(inv),
        cameraPosition: cam.position.toArray(),
        worldToTex: worldToTex(GRID),
        mrDims: GRID.dims,
        mr0,
        lut,
        params: volumeMaterialParams(config, { hasUltrasound: false, mrLayout }),
        refStepMm: 1.48,
        background: [0, 0, 0],
      });
      const compact = renderReference(
        scene(
          packMrGrid(Object.fromEntries(present.map((id) => [id, channels[id]])), layout),
          layout,
        ),
      );
      for (const id of MR_GRID_CHANNELS) config.channels[id].visible = present.includes(id);
      const full = renderReference(
        scene(packMrGrid(Object.fromEntries(present.map((id) => [id, channels[id]])))),
      );
      expect(
        compact.some((v, i) => i % 4 !== 3 && v > 20),
        'the heart is drawn',
      ).toBe(true);
      expect(Buffer.from(compact).equals(Buffer.from(full)), present.join('+')).toBe(true);
    }
  });

  it('occupancy ranges from a compact texel are the full texel’s for the channels present', () => {
    const blocks = blockDims(GRID.dims);
    const two = mrGridLayout(['mr', 'rav']);
    const a = emptyRanges(blocks, 4);
    foldMrGridRanges(a, packMrGrid({ mr: channels.mr, rav: channels.rav }, two), GRID.dims, two);
    const b = emptyRanges(blocks, 4);
    foldMrGridRanges(b, packMrGrid({ mr: channels.mr, rav: channels.rav }), GRID.dims);
    const empty = emptyRanges(blocks, 4);
    for (let i = 0; i < a.length; i += 8) {
      for (const id of ['mr', 'rav'] as const)
        for (const h of [0, 1]) expect(a[i + 2 * TEXEL[id] + h]).toBe(b[i + 2 * TEXEL[id] + h]);
      for (const id of ['laa', 'myo'] as const)
        expect(a.subarray(i + 2 * TEXEL[id], i + 2 * TEXEL[id] + 2)).toEqual(
          empty.subarray(i + 2 * TEXEL[id], i + 2 * TEXEL[id] + 2),
        );
    }
  });
});

/** The fold as first written, voxel by voxel (every block whose footprint holds it). */
function naiveMrFold(
  texels: Uint8Array,
  dims: readonly number[],
  stride: number,
  comps: [number, number][],
) {
  const [nx, ny, nz] = dims as [number, number, number];
  const B = 8;
  const [bx, by] = blockDims(dims as [number, number, number]);
  const r = emptyRanges(blockDims(dims as [number, number, number]), 4);
  for (let k = 0; k < nz; k++)
    for (let j = 0; j < ny; j++)
      for (let i = 0; i < nx; i++) {
        const v = ((k * ny + j) * nx + i) * stride;
        for (
          let kb = Math.max(0, Math.floor((k - 1) / B));
          kb <= Math.min(Math.ceil(nz / B) - 1, Math.floor((k + 1) / B));
          kb++
        )
          for (
            let jb = Math.max(0, Math.floor((j - 1) / B));
            jb <= Math.min(by - 1, Math.floor((j + 1) / B));
            jb++
          )
            for (
              let ib = Math.max(0, Math.floor((i - 1) / B));
              ib <= Math.min(bx - 1, Math.floor((i + 1) / B));
              ib++
            )
              for (const [c, slot] of comps) {
                const q = ((kb * by + jb) * bx + ib) * 8 + slot;
                r[q] = Math.min(r[q]!, texels[v + c]!);
                r[q + 1] = Math.max(r[q + 1]!, texels[v + c]!);
              }
      }
  return r;
}

describe('occupancy folds', () => {
  it('block by block equals voxel by voxel, for every layout', () => {
    for (const present of [['mr'], ['mr', 'myo'], [...MR_GRID_CHANNELS]] as ChannelId[][]) {
      const layout = mrGridLayout(present);
      const texels = packMrGrid(
        Object.fromEntries(present.map((id) => [id, channels[id]])),
        layout,
      );
      const got = emptyRanges(blockDims(GRID.dims), 4);
      foldMrGridRanges(got, texels, GRID.dims, layout);
      const comps = Object.entries(layout.texel).map(
        ([id, c]) => [c, 2 * TEXEL[id as ChannelId]] as [number, number],
      );
      expect(got, present.join('+')).toEqual(
        naiveMrFold(texels, GRID.dims, layout.components, comps),
      );
    }
  });
  it('the ultrasound fold covers every block a voxel or its neighbours land in, as before', () => {
    const usDims = [23, 19, 17] as const;
    const us = Uint8Array.from(
      { length: usDims[0] * usDims[1] * usDims[2] },
      (_, i) => (i * 37) % 251,
    );
    // US voxel → MR texture: rotated, scaled into the middle of the MR box.
    const c = Math.cos(0.4),
      s = Math.sin(0.4);
    const m = [
      0.02 * c,
      -0.02 * s,
      0,
      0.3,
      0.02 * s,
      0.02 * c,
      0,
      0.25,
      0,
      0,
      0.025,
      0.3,
      0,
      0,
      0,
      1,
    ];
    const got = emptyRanges(blockDims(GRID.dims), 1);
    foldUsRanges(got, us, usDims, m, GRID.dims);
    const [bx, by, bz] = blockDims(GRID.dims);
    const want = emptyRanges(blockDims(GRID.dims), 1);
    for (let k = 0; k < usDims[2]; k++)
      for (let j = 0; j < usDims[1]; j++)
        for (let i = 0; i < usDims[0]; i++) {
          const x = us[(k * usDims[1] + j) * usDims[0] + i]!;
          const t = [0, 1, 2].map(
            (r) => m[4 * r]! * i + m[4 * r + 1]! * j + m[4 * r + 2]! * k + m[4 * r + 3]!,
          );
          const b = t.map((v, a) => Math.floor((v * GRID.dims[a]!) / 8));
          for (let dk = -1; dk <= 1; dk++)
            for (let dj = -1; dj <= 1; dj++)
              for (let di = -1; di <= 1; di++) {
                const [p, q, w] = [b[0]! + di, b[1]! + dj, b[2]! + dk];
                if (p < 0 || q < 0 || w < 0 || p >= bx || q >= by || w >= bz) continue;
                const r = ((w * by + q) * bx + p) * 2;
                want[r] = Math.min(want[r]!, x);
                want[r + 1] = Math.max(want[r + 1]!, x);
              }
        }
    for (let r = 0; r < want.length; r += 2) want[r] = 0; // outside the US grid the shader reads 0
    expect(got).toEqual(want);
  });
});

describe('resolution levels', () => {
  it('a coarser grid spans the same world box', () => {
    for (const level of [1, 2, 3]) {
      const g = gridAtLevel(GRID, level);
      expect(g.dims).toEqual(levelDims(GRID.dims, level));
      const a = texToWorld(GRID),
        b = texToWorld(g);
      for (let i = 0; i < 16; i++) expect(b[i]).toBeCloseTo(a[i]!, 9);
      for (let c = 0; c < 3; c++)
        expect(g.spacing[c]).toBeCloseTo((GRID.spacing[c]! * GRID.dims[c]!) / g.dims[c]!, 9);
    }
  });

  it('area averaging keeps a constant, the mean of even dims, and the range of a mask', () => {
    expect(downsample(new Uint8Array(7 * 5 * 3).fill(200), [7, 5, 3], 1)).toEqual(
      new Uint8Array(4 * 3 * 2).fill(200),
    );
    const d = [56, 40, 34];
    const mean = (v: Uint8Array) => v.reduce((s, x) => s + x, 0) / v.length;
    const half = downsample(channels.mr, d, 1);
    expect(half.length).toBe(28 * 20 * 17);
    expect(Math.abs(mean(half) - mean(channels.mr))).toBeLessThan(0.5); // rounding only
    const m = downsample(channels.laa, d, 2);
    expect(Math.max(...m)).toBeLessThanOrEqual(255);
    expect(
      m.some((v) => v > 0 && v < 255),
      'soft edges stay soft',
    ).toBe(true);
  });

  it('chooses the finest level that fits, and refuses by name past the last', () => {
    const grids = [{ dims: [170, 115, 100], phases: 20, bytesPerVoxel: 4 }];
    expect(chooseLevel(grids, 2 ** 30, 2048).level).toBe(0);
    const l1 = chooseLevel(grids, 40 * 2 ** 20, 2048);
    expect(l1.level).toBe(1);
    expect(l1.bytes).toBe(85 * 58 * 50 * 20 * 4);
    expect(chooseLevel(grids, 2 ** 30, 100).level).toBe(1); // 170 > the largest 3D texture
    expect(() => chooseLevel(grids, 2 ** 18, 2048)).toThrow(
      /needs 149 MB of textures .* GPU budget/,
    );
  });
});

describe('decodePhase (the residency workers’ job)', () => {
  const entryFor = async (channel: string, data: Uint8Array) => {
    const packed = await gzip(data);
    const entry: ChunkEntry = {
      channel,
      phase: 0,
      file: `chunks/${channel}-0.gz`,
      encoding: 'gzip',
      bytes: packed.length,
      rawBytes: data.length,
      sha256: await sha256Hex(packed),
    };
    return { entry, packed };
  };

  it('checks, inflates, packs and folds as the page did on its own, at any level', async () => {
    const layout = mrGridLayout(['mr', 'laa', 'myo', 'rav']);
    const read = await Promise.all(MR_GRID_CHANNELS.map((id) => entryFor(id, channels[id])));
    for (const level of [0, 1]) {
      const dims = levelDims(GRID.dims, level);
      const r = await decodePhase({
        kind: 'mr',
        entries: read.map((x) => x.entry),
        packed: read.map((x) => x.packed),
        dims: GRID.dims,
        level,
        mrLayout: layout,
        mrDims: dims,
      });
      const want = packMrGrid(
        Object.fromEntries(
          MR_GRID_CHANNELS.map((id) => [id, downsample(channels[id], GRID.dims, level)]),
        ),
      );
      expect(Buffer.from(r.texels).equals(Buffer.from(want))).toBe(true);
      const ranges = emptyRanges(blockDims(dims), 4);
      foldMrGridRanges(ranges, want, dims);
      const merged = emptyRanges(blockDims(dims), 4);
      mergeRanges(merged, r.ranges);
      expect(merged).toEqual(ranges);
    }
  });

  it('a changed byte is refused by its checksum, naming the file', async () => {
    const { entry, packed } = await entryFor('mr', channels.mr);
    packed[40]! ^= 1;
    const job = {
      kind: 'mr' as const,
      entries: [entry],
      packed: [packed],
      dims: GRID.dims,
      level: 0,
      mrLayout: mrGridLayout(['mr']),
      mrDims: GRID.dims,
    };
    const err = await decodePhase(job).catch((e: unknown) => e);
    expect(err).toBeInstanceOf(StudyError);
    expect((err as StudyError).message).toMatch(/^chunks\/mr-0\.gz: checksum mismatch/);
  });
});
