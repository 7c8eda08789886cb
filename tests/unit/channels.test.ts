/**
 * The channel table (app/shared/study/channels.ts) is the only place a channel's texel
 * component and lookup-table row are written: the shader gets them as defines, so no GLSL
 * source may hard-code them, and every channel the shader names is a row of the table.
 */
import { readdirSync, readFileSync } from 'node:fs';
import { describe, expect, it } from 'vitest';
import {
  CHANNELS,
  channelLayoutDefines,
  channelMacro,
  CHANNELS_BY_ROW,
  GRID_ORDER,
  MR_GRID_CHANNELS,
} from '../../app/shared/schema/channels.ts';
import { resolveIncludes } from '../../app/shared/render/shaderInclude.ts';
import { SHADER_SWITCHES } from '../../app/shared/render/shaderSwitches.ts';
import { defaultVolumeConfig, volumeMaterialParams } from '../../app/shared/render/volumeParams.ts';
import { STRUCTURES } from '../../preprocess/import/pipeline.ts';
import { createPhantom } from '../../app/shared/phantom/phantom.ts';

const dir = 'shaders';
const chunks = Object.fromEntries(
  readdirSync(`${dir}/chunks`).map((f) => [
    f.replace(/\.glsl$/, ''),
    readFileSync(`${dir}/chunks/${f}`, 'utf8'),
  ]),
);
const sources = [
  readFileSync(`${dir}/volume.frag.glsl`, 'utf8'),
  ...Object.values(chunks),
  readFileSync(`${dir}/volume.vert.glsl`, 'utf8'),
];
const fragment = resolveIncludes(
  'volume.frag.glsl',
  readFileSync(`${dir}/volume.frag.glsl`, 'utf8'),
  chunks,
).code;
/** The GLSL with comments removed. */
const code = (s: string) => s.replace(/\/\/.*$/gm, '').replace(/\/\*[\s\S]*?\*\//g, '');

describe('channel table', () => {
  it('no shader source defines a LUT row, a texel component or the row count', () => {
    for (const s of sources) {
      expect(code(s)).not.toMatch(/#define\s+(ROW_|TEXEL_|NUM_LUT_ROWS)/);
      expect(code(s)).not.toMatch(/u(Blend|Brightness)\[\s*\d+\s*\]/); // sized by NUM_LUT_ROWS
    }
  });
  it('every channel macro the shader reads is defined by the table, and every channel is read', () => {
    const layout = channelLayoutDefines();
    const used = new Set(code(fragment).match(/\b(ROW|TEXEL|CH)_[A-Z]+\b/g));
    for (const m of used) {
      const known = m.startsWith('CH_')
        ? (SHADER_SWITCHES as readonly string[]).includes(m)
        : m in layout;
      expect(known, `${m} is not from the channel table`).toBe(true);
    }
    for (const c of CHANNELS)
      for (const prefix of ['CH', 'ROW'] as const)
        expect(used.has(channelMacro(prefix, c.id)), `${channelMacro(prefix, c.id)} unused`).toBe(
          true,
        );
    for (const id of MR_GRID_CHANNELS) expect(used.has(channelMacro('TEXEL', id))).toBe(true);
  });
  it('the material params carry the layout, and per-channel uniforms follow the LUT rows', () => {
    const c = defaultVolumeConfig();
    c.channels.laa.blend = 0.3;
    c.channels.myo.brightness = 2.5;
    const p = volumeMaterialParams(c, { hasUltrasound: true });
    expect(p.defines).toMatchObject(channelLayoutDefines());
    for (const [row, id] of CHANNELS_BY_ROW.entries()) {
      expect(p.uniforms.uBlend[row]).toBe(c.channels[id].blend);
      expect(p.uniforms.uBrightness[row]).toBe(c.channels[id].brightness);
    }
  });
  it("the importer's structures and the phantom's channels are the table's", () => {
    expect(STRUCTURES.map((s) => [s.id, s.label, s.structure])).toEqual([
      ['laa', 1, 'left-atrium+aorta'],
      ['myo', 2, 'lv-myocardium'],
      ['rav', 3, 'right-atrium+ventricle'],
    ]);
    const phantom = createPhantom();
    expect(phantom.description.channels.map((c) => c.id)).toEqual(GRID_ORDER.map((c) => c.id));
  });
});
