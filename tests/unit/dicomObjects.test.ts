/**
 * The DICOM export's pure parts (preprocess/export/), without a PACS: every code it uses is in
 * docs/dicom-export.md with its meaning; the SR's edge cases (a phase the planner could not
 * measure, a rim with no value) read back from dcmjs as DICOM says they must be written; the
 * SEG's planes from an oblique grid, and a sheared one refused; source instances placed on the
 * grid by position and trigger time, and refused by reason; UIDs, names, character sets.
 * (tests/node/dicomExport.test.ts is the whole export against Orthanc and dcmtk.)
 */
import { readFileSync } from 'node:fs';
import dcmjs, { type NaturalDataset } from 'dcmjs';
import { describe, expect, it } from 'vitest';
import type { ReportInput } from '../../app/shared/plan/report.ts';
import { RIMS } from '../../app/shared/schema/rims.ts';
import type { Grid } from '../../app/shared/study/schema.ts';
import { ALL_CODES, RIM_CODES } from '../../preprocess/import/dicomCodes.ts';
import {
  encodePart10,
  newStudyModules,
  newUid,
  type SourceInstance,
} from '../../preprocess/export/dicomDataset.ts';
import { gridPlanes } from '../../preprocess/export/segDocument.ts';
import { sourceFrameRefs } from '../../preprocess/export/sourceFrames.ts';
import { buildMeasurementReport, personName } from '../../preprocess/export/srDocument.ts';

type Seq = NaturalDataset[];
const read = (bytes: Uint8Array): NaturalDataset => {
  const { DicomMessage, DicomMetaDictionary } = dcmjs.data;
  const b = bytes.buffer.slice(bytes.byteOffset, bytes.byteOffset + bytes.byteLength);
  return DicomMetaDictionary.naturalizeDataset(DicomMessage.readFile(b as ArrayBuffer).dict);
};
/**
 * Text inside a sequence as written: dcmjs 0.52's reader decodes nested items as Latin-1
 * whatever Specific Character Set says (the top level is right; dcmdump reads both right).
 */
const nested = (s: unknown) => Buffer.from(String(s), 'latin1').toString('utf8');
const meaning = (item: NaturalDataset) =>
  (item.ConceptNameCodeSequence as Seq)[0]!.CodeMeaning as string;

describe('the export codes', () => {
  it('docs/dicom-export.md lists every code with its scheme and meaning', () => {
    const doc = readFileSync('docs/dicom-export.md', 'utf8');
    for (const c of ALL_CODES)
      expect(doc, c.value).toMatch(
        new RegExp(`\\| \`${c.value}\` +\\| ${c.scheme} +\\| ${c.meaning} +\\|`),
      );
    // The rims by the names the app shows (schema/rims.ts).
    expect(Object.values(RIM_CODES).map((c) => c.meaning)).toEqual(
      RIMS.map((r) => `${r.name} rim`),
    );
  });
});

describe('the SR', () => {
  const phase = (over: object) => ({
    ok: true,
    maxDiameterMm: 14.256,
    minDiameterMm: 9.5,
    areaMm2: 101.2,
    rimsMm: { aorta: 3.2, svc: 12, ivc: null, avValves: 9, posterior: 7.004 },
    septalLengthMm: 41,
    ...over,
  });
  const input = {
    study: { phaseTimes: [0, 0.5], heartRateBpm: 60 },
    participants: [{ name: 'Dr. Zoë\tLi \\ Ward', role: 'editor', fingerprint: null }],
    device: { model: 'ASO 17.5 mm', waistMm: 17.5, laDiscMm: 31.5, raDiscMm: 27.5 },
    fit: { suggestion: null, warnings: [{ severity: 'danger', text: 'Undersized – by 1 mm.' }] },
    plan: { phases: [phase({}), { ok: false, reason: 'no septum found', ms: 1 }] },
  } as unknown as ReportInput;
  const ctx = { modules: newStudyModules(new Date(0)), now: new Date(0), source: null };
  const series = { modality: 'SR' as const, uid: newUid(), number: 1, description: 'x' };
  const sr = read(encodePart10(buildMeasurementReport(input, ctx, series, newUid())));

  it('a rim with no value, a phase not measured, a device between catalogue sizes', () => {
    const measurements = (sr.ContentSequence as Seq).at(-1)!.ContentSequence as Seq;
    const [first, second, device] = measurements.map((g) => g.ContentSequence as Seq);
    const ivc = first!.find((i) => meaning(i) === 'IVC rim')!;
    expect(ivc.MeasuredValueSequence).toEqual([]);
    expect((ivc.NumericValueQualifierCodeSequence as Seq)[0]!.CodeValue).toBe('114006');
    const aortic = first!.find((i) => meaning(i) === 'Aortic rim')!;
    expect((aortic.MeasuredValueSequence as Seq)[0]!.NumericValue).toBe(3.2);
    const max = first!.find((i) => meaning(i) === 'Diameter')!;
    expect((max.MeasuredValueSequence as Seq)[0]!.NumericValue).toBe(14.26);
    expect(second!.map(meaning)).not.toContain('Diameter');
    expect(second!.find((i) => meaning(i) === 'Comment')!.TextValue).toBe(
      'Not measured: no septum found',
    );
    expect(second!.find((i) => meaning(i) === 'Tracking Identifier')!.TextValue).toBe(
      'MR phase 2 of 2 (500.0 ms)',
    );
    const catalogue = device!.find((i) => meaning(i) === 'Catalogue size')!;
    expect(catalogue.TextValue).toBe('none: a 17.5 mm waist lies between catalogue sizes');
    expect(nested(device!.find((i) => meaning(i) === 'Fit warning')!.TextValue)).toBe(
      'danger: Undersized – by 1 mm.',
    );
  });

  it('the observer as a Person Name, and UTF-8 only where the text needs it', () => {
    const observer = (sr.ContentSequence as Seq).find(
      (i) => meaning(i) === 'Person Observer Name',
    )!;
    const [name] = observer.PersonName as { Alphabetic: string }[];
    expect(nested(name!.Alphabetic)).toBe('Dr. Zoë Li Ward');
    expect(sr.SpecificCharacterSet).toBe('ISO_IR 192');
    expect(personName('\u0007')).toBe('Unknown');
    const ascii = read(
      encodePart10({ SOPClassUID: '1.2', SOPInstanceUID: newUid(), PatientID: 'A' }),
    );
    expect(ascii.SpecificCharacterSet).toBeUndefined();
  });

  it('UIDs: 2.25 and a UUID as one decimal, at most 64 characters, never twice', () => {
    const uids = Array.from({ length: 2000 }, newUid);
    for (const u of uids) {
      expect(u).toMatch(/^2\.25\.(0|[1-9]\d*)$/);
      expect(u.length).toBeLessThanOrEqual(64);
    }
    expect(new Set(uids).size).toBe(uids.length);
  });
});

describe('the SEG geometry and its source frames', () => {
  const c = Math.cos(0.3),
    s = Math.sin(0.3);
  // Oblique in-plane axes (1.25 mm, 1.5 mm) and a stack 7 mm apart along the normal.
  const grid: Grid = {
    dims: [4, 3, 2],
    spacing: [1.25, 1.5, 7],
    voxelToWorld: [1.25 * c, 0, -7 * s, 10, 0, 1.5, 0, -20, 1.25 * s, 0, 7 * c, 5, 0, 0, 0, 1],
  };
  it('orientation, spacing (rows first) and each slice origin from voxel→world', () => {
    const p = gridPlanes(grid);
    p.orientation.forEach((v, i) => expect(v).toBeCloseTo([c, 0, s, 0, 1, 0][i]!, 12));
    p.pixelSpacing.forEach((v, i) => expect(v).toBeCloseTo([1.5, 1.25][i]!, 12));
    expect(p.thickness).toBeCloseTo(7, 12);
    p.origin(1).forEach((v, i) => expect(v).toBeCloseTo([10 - 7 * s, -20, 5 + 7 * c][i]!, 12));
    const sheared = { ...grid, voxelToWorld: [...grid.voxelToWorld] };
    sheared.voxelToWorld[4] = 0.3; // j gains an x component: i and j no longer orthogonal
    expect(() => gridPlanes(sheared)).toThrow(/sheared in-plane/);
  });

  it('instances placed by position and by trigger time within each slice, or refused why', () => {
    const inst = (k: number, t: number, over: Partial<SourceInstance> = {}): SourceInstance => ({
      classUid: '1.2.840.10008.5.1.4.1.1.4',
      instanceUid: `1.2.${k}.${t}`,
      position: gridPlanes(grid).origin(k),
      triggerTimeMs: t,
      frames: 1,
      rows: 3,
      columns: 4,
      ...over,
    });
    // Slice 1's trigger times lag slice 0's (a scanner's spread): order within a slice counts.
    const all = [inst(1, 420), inst(0, 400), inst(1, 20), inst(0, 0)];
    const r = sourceFrameRefs(all, grid, 2);
    expect('refs' in r && r.refs.map((p) => p.map((i) => i.instanceUid))).toEqual([
      ['1.2.0.0', '1.2.1.20'],
      ['1.2.0.400', '1.2.1.420'],
    ]);
    const problem = (list: SourceInstance[]) => {
      const x = sourceFrameRefs(list, grid, 2);
      return 'problem' in x ? x.problem : null;
    };
    expect(problem([...all.slice(1)])).toMatch(/slice 2 has 1 instances for 2 phases/);
    expect(problem([...all.slice(1), inst(1, 0, { position: [0, 0, 0] })])).toMatch(
      /does not lie on a slice/,
    );
    expect(problem([...all.slice(1), inst(0, 0, { frames: 20 })])).toMatch(/multi-frame/);
    expect(problem([...all.slice(1), inst(0, 0, { rows: 256 })])).toMatch(/is not 4×3 pixels/);
    expect(problem([...all.slice(1), inst(0, 0, { triggerTimeMs: null })])).toMatch(
      /no ImagePositionPatient or TriggerTime/,
    );
  });
});
