/**
 * CT as CT (issue 34 item 6): the primary channel's CT presets are written in HU and placed on a
 * study's byte axis through its `values`, so a table entry means the same HU on any scale; the
 * preset a study shows is derived from its scanner and the document's name (an MR name on a CT
 * shows the CT default, nothing written); an MR study projects exactly as before.
 */
import { describe, expect, it } from 'vitest';
import * as Y from 'yjs';
import { buildLut } from '../../app/shared/render/lut.ts';
import { defaultVolumeConfig } from '../../app/shared/render/volumeParams.ts';
import { projectScene } from '../../app/shared/scene/project.ts';
import { defaultScene, readScene, setChannel } from '../../app/shared/scene/sceneDoc.ts';
import { channelName } from '../../app/shared/schema/channels.ts';
import {
  axisToHu,
  byteOfHu,
  CT_VALUES,
  huOfByte,
  huToAxis,
  MR_IMAGE,
  primaryImage,
  type HuValues,
  type PrimaryImage,
} from '../../app/shared/schema/ctValues.ts';
import { channelFields, isLutPoints } from '../../app/shared/schema/fields.ts';
import {
  CT_LUT_PRESETS,
  DEFAULT_LUTS,
  effectivePreset,
  LUT_PRESETS,
  lutPresetNames,
  presetPoints,
  type HuPoint,
} from '../../app/shared/schema/lutPresets.ts';
import { footer, studyLine, type ReportInput } from '../../app/shared/plan/reportText.ts';

const ct = (values: HuValues): PrimaryImage => ({ scanner: 'CT', values });
const CT_NAMES = Object.keys(CT_LUT_PRESETS);

/** A preset's colour and opacity at `hu`, interpolated in HU (the oracle for the placement). */
function atHu(points: readonly HuPoint[], hu: number): number[] {
  const p = [...points].sort((a, b) => a.hu - b.hu);
  const rgba = (q: HuPoint) => [q.r, q.g, q.b, q.a];
  if (hu <= p[0]!.hu) return rgba(p[0]!);
  if (hu >= p.at(-1)!.hu) return rgba(p.at(-1)!);
  const k = p.findIndex((q) => q.hu >= hu);
  const f = (hu - p[k - 1]!.hu) / (p[k]!.hu - p[k - 1]!.hu);
  return rgba(p[k - 1]!).map((v, c) => v + (rgba(p[k]!)[c]! - v) * f);
}

describe('the CT scale', () => {
  it('byte 0 is −1024 HU and 255 is 2036 HU, 12 HU a step', () => {
    expect(huOfByte(CT_VALUES, 0)).toBe(-1024);
    expect(huOfByte(CT_VALUES, 255)).toBe(2036);
    expect(byteOfHu(CT_VALUES, 400)).toBe(119);
    expect(byteOfHu(CT_VALUES, -5000)).toBe(0);
    expect(byteOfHu(CT_VALUES, 5000)).toBe(255);
    for (const x of [0, 0.25, 1])
      expect(huToAxis(axisToHu(x, CT_VALUES), CT_VALUES)).toBeCloseTo(x);
  });
  it("a manifest's primary modality: absent scanner is MR, a CT keeps its values", () => {
    expect(primaryImage(undefined)).toEqual(MR_IMAGE);
    expect(primaryImage({})).toEqual(MR_IMAGE);
    const values = { unit: 'HU', offset: -2000, step: 16 } as const;
    expect(primaryImage({ scanner: 'CT', values })).toEqual({ scanner: 'CT', values });
    expect(primaryImage({ scanner: 'MR', values })).toEqual(MR_IMAGE);
  });
});

describe('CT presets, placed through the study’s values', () => {
  // The importer's scale, a wider one, and one that ends below some presets' points (cut).
  const scales: HuValues[] = [
    CT_VALUES,
    { unit: 'HU', offset: -2048, step: 16 },
    { unit: 'HU', offset: -300, step: 4 },
  ];
  for (const v of scales)
    it(`every byte of a table means its HU's colour (offset ${v.offset}, step ${v.step})`, () => {
      for (const name of CT_NAMES) {
        const placed = presetPoints('mr', name, ct(v));
        expect(isLutPoints(placed), `${name}: a valid table for the document`).toBe(true);
        expect(placed[0]!.x).toBe(0);
        expect(placed.at(-1)!.x).toBe(1);
        const lut = buildLut(placed);
        const hu = CT_LUT_PRESETS[name as keyof typeof CT_LUT_PRESETS];
        for (let b = 0; b < 256; b++) {
          const want = atHu(hu, huOfByte(v, b)).map((c) => 255 * c);
          const got = Array.from(lut.subarray(4 * b, 4 * b + 4));
          got.forEach((g, c) =>
            expect(Math.abs(g - want[c]!), `${name} byte ${b} component ${c}`).toBeLessThanOrEqual(
              1,
            ),
          );
        }
      }
    });

  it('blood pool opaque at 250–600 HU, muscle clear; calcium white from ≈ 400 HU, the rest clear', () => {
    const alpha = (name: string, hu: number) =>
      buildLut(presetPoints('mr', name, ct(CT_VALUES)))[4 * byteOfHu(CT_VALUES, hu) + 3]! / 255;
    expect(alpha('contrast blood pool', 60)).toBe(0);
    expect(alpha('contrast blood pool', 400)).toBeGreaterThan(0.25);
    expect(alpha('contrast blood pool', 600)).toBeGreaterThan(0.4);
    expect(alpha('myocardium', 100)).toBeGreaterThan(0.1);
    expect(alpha('myocardium', 400)).toBeLessThan(0.05);
    for (const hu of [-1000, 60, 300]) expect(alpha('calcium', hu)).toBeLessThanOrEqual(0.01);
    expect(alpha('calcium', 800)).toBeGreaterThan(0.6);
    expect(alpha('greyscale', -900)).toBe(0);
  });

  it('the same HU gets the same entry on another scale', () => {
    const other: HuValues = { unit: 'HU', offset: -2048, step: 16 };
    // Values on a byte of both scales (every 48 HU from −1024): −64, 128, 416, 656, 992 HU.
    for (const name of CT_NAMES)
      for (const hu of [0, 20, 24, 30, 35, 42].map((k) => -1024 + 48 * k)) {
        const a = buildLut(presetPoints('mr', name, ct(CT_VALUES)));
        const b = buildLut(presetPoints('mr', name, ct(other)));
        const i = byteOfHu(CT_VALUES, hu),
          j = byteOfHu(other, hu);
        for (let c = 0; c < 4; c++)
          expect(
            Math.abs(a[4 * i + c]! - b[4 * j + c]!),
            `${name} at ${hu} HU`,
          ).toBeLessThanOrEqual(1);
      }
  });

  it('an MR study keeps its presets: same names, same points', () => {
    expect(lutPresetNames('mr')).toEqual(Object.keys(LUT_PRESETS.mr));
    for (const name of lutPresetNames('mr'))
      expect(presetPoints('mr', name)).toBe(LUT_PRESETS.mr[name as keyof typeof LUT_PRESETS.mr]);
    // The other channels have no CT presets: a CT study lists and draws theirs.
    expect(lutPresetNames('laa', 'CT')).toEqual(lutPresetNames('laa'));
    expect(presetPoints('laa', DEFAULT_LUTS.laa, ct(CT_VALUES))).toBe(
      presetPoints('laa', DEFAULT_LUTS.laa),
    );
  });
});

describe('the preset a study shows', () => {
  it('a CT lists its presets only; the document field takes either scanner’s', () => {
    expect(lutPresetNames('mr', 'CT')).toEqual([
      'contrast blood pool',
      'myocardium',
      'calcium',
      'greyscale',
    ]);
    expect(channelFields('mr').lut.values).toEqual([
      ...Object.keys(LUT_PRESETS.mr),
      'contrast blood pool',
      'myocardium',
      'calcium',
    ]);
    expect(channelFields('mr').lut.default).toBe('blood pool');
  });

  it('an MR name on a CT shows the CT default; a shared or CT name stays; MR studies as before', () => {
    expect(effectivePreset('mr', 'blood pool', 'CT')).toBe('contrast blood pool');
    expect(effectivePreset('mr', 'blood and muscle', 'CT')).toBe('contrast blood pool');
    expect(effectivePreset('mr', 'greyscale', 'CT')).toBe('greyscale');
    expect(effectivePreset('mr', 'calcium', 'CT')).toBe('calcium');
    expect(effectivePreset('mr', 'blood and muscle')).toBe('blood and muscle');
    expect(effectivePreset('mr', 'calcium')).toBe('blood pool');
  });

  it('projecting the default document onto a CT shows its default without a write or a rejection', () => {
    const doc = new Y.Doc();
    const base = defaultScene();
    const before = Y.encodeStateAsUpdate(doc);
    const onCt = projectScene(readScene(doc, base).state, defaultVolumeConfig(), DEFAULT_LUTS, {
      scanner: 'CT',
      values: CT_VALUES,
    });
    expect(onCt.luts).toEqual({ ...DEFAULT_LUTS, mr: 'contrast blood pool' });
    expect(onCt.rejected).toEqual([]);
    expect(Y.encodeStateAsUpdate(doc)).toEqual(before);
    const onMr = projectScene(readScene(doc, base).state, defaultVolumeConfig(), DEFAULT_LUTS);
    expect(onMr).toEqual({ luts: DEFAULT_LUTS, image: MR_IMAGE, customLuts: {}, rejected: [] });
    // A choice in the panel writes as usual, and every peer's CT shows it.
    setChannel(doc, 'mr', { lut: 'calcium' }, 'me');
    const chosen = readScene(doc, base).state;
    expect(chosen.channels.mr.lut).toBe('calcium');
    expect(projectScene(chosen, defaultVolumeConfig(), DEFAULT_LUTS, ct(CT_VALUES)).luts.mr).toBe(
      'calcium',
    );
    // …and an MR study opened on that document (not a real session: one document, one study)
    // shows its own default.
    expect(projectScene(chosen, defaultVolumeConfig(), DEFAULT_LUTS).luts.mr).toBe('blood pool');
  });
});

describe('the primary channel’s name', () => {
  it('is CT on a CT study, MR otherwise; the other channels keep theirs', () => {
    expect(channelName('mr', 'CT')).toBe('CT');
    expect(channelName('mr')).toBe('MR');
    expect(channelName('us', 'CT')).toBe('Ultrasound');
    expect(channelName('laa', 'CT')).toBe('Left atrium + aorta');
  });
  it('the report names the image by the scanner', () => {
    const r = (scanner?: 'CT') =>
      ({
        study: { label: 'S', mrPhases: 3, heartRateBpm: 70, ...(scanner ? { scanner } : {}) },
      }) as ReportInput;
    expect(studyLine(r())).toBe('S · 3 MR phases · 70 bpm');
    expect(studyLine(r('CT'))).toBe('S · 3 CT phases · 70 bpm');
    expect(footer(r())).toContain("the study's masks and MR by");
    expect(footer(r('CT'))).toContain("the study's masks and CT by");
  });
});
