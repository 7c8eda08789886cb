import { describe, expect, it } from 'vitest';
import {
  cycleTime,
  mrPhases,
  phasePosition,
  usPhases,
  type Playback,
} from '../../app/shared/render/playback.ts';
import { definesKey } from '../../app/shared/render/shaderSwitches.ts';
import { defaultVolumeConfig, volumeMaterialParams } from '../../app/shared/render/volumeParams.ts';
import {
  blockDims,
  emptyRanges,
  foldMrGridRanges,
  foldUsRanges,
  occupancyGrid,
} from '../../app/shared/render/occupancy.ts';
import { channelLayoutDefines } from '../../app/shared/schema/channels.ts';
import { buildLutRows } from '../../app/shared/render/lut.ts';
import { DEFAULT_LUTS, presetPoints } from '../../app/shared/schema/lutPresets.ts';

const pb = (over: Partial<Playback> = {}): Playback => ({
  playing: true,
  bpm: 60,
  phaseAtAnchor: 0,
  anchorTime: 1000,
  mode: 'cyclic',
  ...over,
});

describe('playback clock', () => {
  it('plays one R-R interval per beat: 20 phases per second at 60 bpm', () => {
    expect(phasePosition(pb(), 1000, 20)).toBe(0);
    expect(phasePosition(pb(), 1500, 20)).toBeCloseTo(10, 9);
    expect(phasePosition(pb(), 2000, 20)).toBeCloseTo(0, 9);
    expect(phasePosition(pb({ bpm: 120 }), 1250, 20)).toBeCloseTo(10, 9);
    expect(phasePosition(pb({ playing: false, phaseAtAnchor: 7 }), 99999, 20)).toBe(7);
  });
  it('ping-pong runs 0 → 19 → 0', () => {
    const at = (ms: number) => phasePosition(pb({ mode: 'pingpong' }), 1000 + ms, 20);
    expect(at(950)).toBeCloseTo(19, 9);
    expect(at(1000)).toBeCloseTo(18, 9);
    expect(at(1900)).toBeCloseTo(0, 9);
  });
  it('interpolates between neighbours, wrapping in cyclic mode only', () => {
    expect(mrPhases(19.25, 20, 'cyclic', true)).toEqual({ k0: 19, k1: 0, frac: 0.25 });
    expect(mrPhases(19.25, 20, 'pingpong', true)).toEqual({ k0: 19, k1: 19, frac: 0 });
    expect(mrPhases(3.7, 20, 'cyclic', false)).toEqual({ k0: 3, k1: 3, frac: 0 });
  });
  it('maps the 14 ultrasound volumes to MR phases by time, not index', () => {
    const mrT = Array.from({ length: 20 }, (_, k) => k / 20);
    const usT = Array.from({ length: 14 }, (_, k) => k / 14);
    const t = cycleTime({ k0: 10, k1: 10, frac: 0 }, mrT);
    expect(t).toBe(0.5);
    expect(usPhases(t, usT, false)).toEqual({ k0: 7, k1: 7, frac: 0 });
    const u = usPhases(0.97, usT, true);
    expect(u.k0).toBe(13);
    expect(u.k1).toBe(0);
    expect(u.frac).toBeCloseTo((0.97 - 13 / 14) * 14, 9);
  });
});

describe('volumeMaterialParams', () => {
  it('turns discrete options into defines and continuous values into uniforms', () => {
    const c = defaultVolumeConfig();
    const p = volumeMaterialParams(c, { hasUltrasound: true });
    const layout = Object.keys(channelLayoutDefines());
    expect(
      Object.keys(p.defines)
        .filter((k) => !layout.includes(k))
        .sort(),
    ).toEqual([
      'CH_LAA',
      'CH_MR',
      'CH_MYO',
      'CH_RAV',
      'NUM_CLIP_PLANES',
      'USE_JITTER', // on by default (no wood-grain rings)
      'USE_SHADING',
      'USE_SKIPPING',
    ]);
    expect(p.uniforms.uBlend).toHaveLength(5);
    c.channels.us.visible = true;
    c.clipPlanes.push([0, 0, 2, 4]);
    const q = volumeMaterialParams(c, { hasUltrasound: true });
    expect(q.defines.CH_US).toBe('');
    expect(q.defines.NUM_CLIP_PLANES).toBe('1');
    expect(q.uniforms.uClipPlanes[0]).toEqual([0, 0, 1, 2]); // normalised
    expect(volumeMaterialParams(c, { hasUltrasound: false }).defines.CH_US).toBeUndefined();
    expect(definesKey(q.defines)).not.toBe(definesKey(p.defines));
    // A channel at zero blend costs nothing either.
    c.channels.mr.blend = 0;
    expect(volumeMaterialParams(c, { hasUltrasound: true }).defines.CH_MR).toBeUndefined();
  });
  it('rejects NaN and out-of-range values', () => {
    const bad: [string, (c: ReturnType<typeof defaultVolumeConfig>) => void][] = [
      ['blend', (c) => (c.channels.mr.blend = NaN)],
      ['brightness', (c) => (c.channels.laa.brightness = 9)],
      ['stepMm', (c) => (c.stepMm = 0)],
      ['stepMm', (c) => (c.stepMm = Infinity)],
      ['maxSteps', (c) => (c.maxSteps = 1.5)],
      ['clipping planes', (c) => (c.clipPlanes = Array.from({ length: 7 }, () => [1, 0, 0, 0]))],
      ['non-zero normal', (c) => c.clipPlanes.push([0, 0, 0, 1])],
      ['finite', (c) => c.clipPlanes.push([1, 0, NaN, 1])],
      ['Phong', (c) => (c.phong.shininess = 0)],
      ['jitterSeed', (c) => (c.jitterSeed = -1)],
    ];
    for (const [msg, mutate] of bad) {
      const c = defaultVolumeConfig();
      mutate(c);
      expect(() => volumeMaterialParams(c, { hasUltrasound: true }), msg).toThrow(msg);
    }
  });
});

describe('empty-space skipping occupancy', () => {
  const dims = [16, 16, 16] as const;
  it('marks only blocks whose value range meets a visible LUT opacity, with a one-voxel border', () => {
    const texels = new Uint8Array(16 ** 3 * 4);
    // One bright MR voxel at (8, 3, 3): block (1, 0, 0); its trilinear footprint reaches block (0, 0, 0).
    texels[((3 * 16 + 3) * 16 + 8) * 4] = 250;
    const ranges = emptyRanges(blockDims(dims), 4);
    foldMrGridRanges(ranges, texels, dims);
    const config = defaultVolumeConfig();
    const lut = buildLutRows({
      mr: presetPoints('mr', 'blood pool'),
      us: presetPoints('us', DEFAULT_LUTS.us),
      laa: presetPoints('laa', DEFAULT_LUTS.laa),
      myo: presetPoints('myo', DEFAULT_LUTS.myo),
      rav: presetPoints('rav', DEFAULT_LUTS.rav),
    });
    const occ = occupancyGrid(ranges, null, lut, config.channels);
    expect(Array.from(occ)).toEqual([255, 255, 0, 0, 0, 0, 0, 0]);
    config.channels.mr.visible = false;
    expect(Array.from(occupancyGrid(ranges, null, lut, config.channels))).toEqual([
      0, 0, 0, 0, 0, 0, 0, 0,
    ]);
  });
  it('ultrasound voxels widen the MR blocks they land in and their neighbours', () => {
    const us = new Uint8Array(8).fill(200);
    const ranges = emptyRanges(blockDims(dims), 1);
    // 2×2×2 US voxels placed in MR texture space around (0.8, 0.8, 0.8): block (1, 1, 1).
    foldUsRanges(
      ranges,
      us,
      [2, 2, 2],
      [0.01, 0, 0, 0.8, 0, 0.01, 0, 0.8, 0, 0, 0.01, 0.8, 0, 0, 0, 1],
      dims,
    );
    for (let b = 0; b < 8; b++) expect([ranges[2 * b], ranges[2 * b + 1]]).toEqual([0, 200]);
  });
});
