/**
 * The round trip (issue 32, part 5): what the export writes, the importer and the SR reader
 * read back. The small phantom's MR as a DICOM cine (the MR the imports here read, with its
 * study and frame of reference), the phantom's masks and plan exported as SEG and SR with that
 * cine as their source; then:
 *
 * - `--labels seg.dcm` onto the cine gives the package the SEG's masks (BINARY: the exported
 *   masks at 50 %, voxel for voxel, no registration), and so does the SEG series picked from a
 *   PACS (Orthanc; skipped with the reason where it is missing);
 * - FRACTIONAL gives the soft values, one phase the end-diastolic label map, an unknown segment a
 *   warning — `segLabels` on the cine's grid and UIDs, the function the import calls (each
 *   full import reads the 200-file cine again, ~25 s);
 * - every bad SEG is refused naming the file and the cause: through the whole import, with
 *   nothing at --out, where the SEG alone shows it (truncated, not DICOM, not a SEG: refused
 *   before the MR is read, in the same abort-on-failure import); on the cine's grid and UIDs
 *   for the others (another study or frame of reference, off the grid, another matrix);
 * - the SR read back (srRead.ts) gives the plan's numbers to the SR's 0.01 mm.
 */
import { existsSync, readFileSync, writeFileSync } from 'node:fs';
import { execFileSync } from 'node:child_process';
import { delimiter, join } from 'node:path';
import { afterAll, beforeAll, describe, expect, it } from 'vitest';
import { MASK_CHANNELS } from '../../app/shared/schema/channels.ts';
import { RIMS } from '../../app/shared/schema/rims.ts';
import type { ReportInput } from '../../app/shared/plan/report.ts';
import { openStudy, type Study } from '../../app/shared/study/reader.ts';
import { dirSource } from '../../preprocess/studyFs.ts';
import { runImport } from '../../preprocess/import/nodeImport.ts';
import { importFromDicomWeb } from '../../preprocess/import/nodeDicomweb.ts';
import { segLabels, type MrTarget } from '../../preprocess/import/segLabels.ts';
import { ImportError } from '../../preprocess/import/volume.ts';
import { decimal, encodePart10, newUid } from '../../preprocess/export/dicomDataset.ts';
import {
  buildPlanExport,
  exportContext,
  type PlanFile,
} from '../../preprocess/export/exportPlan.ts';
import { buildSegmentation } from '../../preprocess/export/segDocument.ts';
import { readPlanSr } from '../../preprocess/export/srRead.ts';
import { tempDir } from '../support/importFixtures.ts';
import { dicomFiles, orthancMissing, startOrthanc } from '../support/orthanc.ts';
import { planReportInput, tinyPdf } from '../support/planInput.ts';
import { phantomAsCine } from '../support/pacsStudy.ts';
import type { CineTags } from '../support/studyCine.ts';
import { editSeg, fractionalSeg, moveFrame, segmentType, segOf } from '../support/segVariants.ts';
import { allZero, wrongAt50 } from '../support/segMasks.ts';

const STUDY = '1.2.826.0.1.3680043.9.7777.1';
const CINE: CineTags = {
  seriesUid: '1.2.826.0.1.3680043.9.7777.1.4',
  seriesNumber: 4,
  frameOfReferenceUid: '1.2.826.0.1.3680043.9.7777.1.0.4',
  patientName: 'ROE^RICHARD',
  patientId: 'PID-0815',
};
const AUTHOR = 'Ada Lovelace';

const { dir, remove } = tempDir();
const cine = join(dir, 'cine');
let study: Study; // the phantom's masks, with the cine as its source
let input: ReportInput;
let files: PlanFile[];
const file = (name: PlanFile['name']) => files.find((f) => f.name === name)!.bytes;

/** `bytes` as a file in the temporary folder; its path. */
function put(name: string, bytes: Uint8Array): string {
  const path = join(dir, name);
  writeFileSync(path, bytes);
  return path;
}

beforeAll(async () => {
  // The source block an import of the cine writes, computed (the --labels test checks it).
  ({ study } = await phantomAsCine({ work: dir, out: join(dir, 'with-source'), tags: CINE }));
  const { ctx } = await exportContext(study, null);
  input = await planReportInput(study, AUTHOR);
  files = (await buildPlanExport(study, input, tinyPdf(), ctx)).files;
}, 120_000);
afterAll(remove);

/** The cine's grid, phases and UIDs: what the import hands `segLabels`. */
const onCine = (): MrTarget => {
  const m = study.manifest;
  const delaysMs = m.modalities.mr!.phaseTimes.map((t) => (t * 60_000) / m.heartRateBpm);
  return { grid: m.grids.mr!, delaysMs, ed: 0, source: m.source!.series[0]! };
};
/** A SEG's bytes read and placed on the cine, as the import does. */
async function placed(name: string, bytes: Uint8Array, warnings: string[] = []) {
  return segLabels(await segOf(bytes, name), onCine(), warnings);
}

describe('a SEG read back as the study masks', () => {
  it('--labels seg.dcm, BINARY, every phase: the exported masks at 50 %, voxel for voxel, no registration', async () => {
    const out = join(dir, 'binary');
    const report = await runImport({ mr: [cine], labels: put('seg.dcm', file('seg.dcm')), out });
    const pkg = await openStudy(dirSource(out));
    expect(report.warnings).toEqual([]);
    expect(report.seconds['propagate segmentation']).toBeUndefined();
    const wrong = await wrongAt50(pkg, study);
    expect(allZero(wrong), JSON.stringify(wrong)).toBe(true);
    const ed = await pkg.loadChunk('laa', 0);
    expect(ed.every((v) => v === 0 || v === 255)).toBe(true);
    expect(ed.filter((v) => v).length).toBeGreaterThan(1000);
    expect(pkg.manifest.source).toEqual(study.manifest.source);
  }, 60_000);

  it('FRACTIONAL, every phase: the soft values as they are', async () => {
    const { bytes, expected } = await fractionalSeg(study, file('seg.dcm'));
    const r = await placed('fractional.dcm', bytes);
    if (r.kind !== 'phases') throw new Error('not every phase');
    for (const [c, ch] of MASK_CHANNELS.entries())
      for (const [p, want] of expected[c]!.entries()) {
        let wrong = 0;
        r.masks[p]![c]!.forEach((v, i) => (wrong += +(v !== want[i])));
        expect(wrong, `${ch.id} phase ${p + 1}`).toBe(0);
      }
  });

  it('one phase: the end-diastolic label map (propagated as a label map is)', async () => {
    const m = study.manifest;
    const { ctx } = await exportContext(study, null);
    const ds = await buildSegmentation(
      {
        grid: m.grids.mr!,
        triggerDelaysMs: [0],
        channels: MASK_CHANNELS.map((c) => c.id),
        load: (c) => study.loadChunk(c, 0),
        refs: null,
        author: AUTHOR,
      },
      ctx,
      { modality: 'SEG', uid: newUid(), number: 9002, description: 'ED' },
      newUid(),
    );
    const r = await placed('ed.dcm', encodePart10(ds));
    if (r.kind !== 'ed') throw new Error('not the end-diastolic label map');
    const masks = await Promise.all(MASK_CHANNELS.map((c) => study.loadChunk(c.id, 0)));
    let wrong = 0;
    r.labels.data.forEach((v, i) => {
      const want = MASK_CHANNELS.reduce((l, c, j) => (masks[j]![i]! >= 128 ? c.label : l), 0);
      wrong += +(v !== want);
    });
    expect(wrong).toBe(0);
    expect(r.labels.voxelToWorld).toEqual(m.grids.mr!.voxelToWorld);
  });

  it('Implicit VR Little Endian (dcmconv +ti, sequences of defined length): the same masks', async (ctx) => {
    const dcmconv = (process.env.PATH ?? '')
      .split(delimiter)
      .some((d) => d && existsSync(join(d, 'dcmconv')));
    ctx.skip(
      !dcmconv,
      'dcmtk is not installed (apt-get install dcmtk): dcmconv writes the implicit SEG',
    );
    const implicit = join(dir, 'implicit.dcm');
    execFileSync('dcmconv', ['+ti', put('explicit.dcm', file('seg.dcm')), implicit]);
    const a = await placed('explicit.dcm', file('seg.dcm'));
    const b = await placed('implicit.dcm', readFileSync(implicit));
    if (a.kind !== 'phases' || b.kind !== 'phases') throw new Error('not every phase');
    b.masks.forEach((phase, p) =>
      phase.forEach((m, c) =>
        expect(Buffer.from(m).equals(Buffer.from(a.masks[p]![c]!))).toBe(true),
      ),
    );
  });

  it("another program's SNOMED CT codes (SCT, or SRT) go to the masks that hold them", async () => {
    const la = segmentType(1, ['82471001', 'SCT', 'Left atrium']);
    const rv = segmentType(3, ['53085002', 'SRT', 'Right ventricle']);
    const warnings: string[] = [];
    const r = await placed('snomed.dcm', editSeg(editSeg(file('seg.dcm'), la), rv), warnings);
    const a = await placed('seg.dcm', file('seg.dcm'));
    expect(warnings).toEqual([]);
    if (r.kind !== 'phases' || a.kind !== 'phases') throw new Error('not every phase');
    r.masks.forEach((phase, p) =>
      phase.forEach((m, c) =>
        expect(Buffer.from(m).equals(Buffer.from(a.masks[p]![c]!))).toBe(true),
      ),
    );
  });

  it('a segment no mask holds is named and left out', async () => {
    const warnings: string[] = [];
    const vena = segmentType(2, ['45292006', 'SCT', 'Vena cava']);
    const r = await placed('foreign.dcm', editSeg(file('seg.dcm'), vena), warnings);
    expect(warnings.join(' ')).toMatch(
      /foreign\.dcm: segment\(s\) no mask holds .*: 2 “LV myocardium” \(SCT 45292006 Vena cava\)/,
    );
    if (r.kind !== 'phases') throw new Error('not every phase');
    expect(r.masks[0]![1]!.every((v) => v === 0)).toBe(true);
    expect(r.masks[0]![0]!.some((v) => v === 255)).toBe(true);
  });
});

describe('a bad SEG is refused whole', () => {
  const refusedBy = (e: unknown, name: string, re: RegExp) => {
    expect(e, name).toBeInstanceOf(ImportError);
    expect((e as ImportError).message).toMatch(new RegExp(`^read labels \\(${name}\\): `));
    expect((e as ImportError).problem).toMatch(re);
  };
  /** Through the whole import: refused, nothing at --out. */
  const refused = async (name: string, bytes: Uint8Array, re: RegExp) => {
    const out = join(dir, `refused-${name}`);
    const labels = put(name, bytes);
    refusedBy(await runImport({ mr: [cine], labels, out }).catch((x: unknown) => x), name, re);
    expect(existsSync(out), `${out} exists`).toBe(false);
  };
  /** On the cine's grid and UIDs (the import's check, without reading the cine again). */
  const refusedOnCine = async (name: string, bytes: Uint8Array, re: RegExp) =>
    refusedBy(await placed(name, bytes).catch((x: unknown) => x), name, re);
  const seg = () => file('seg.dcm');
  const uid = (s: string) => s.replace(/\./g, '\\.');

  it('a truncated file, not DICOM, not a SEG: before the MR is read, nothing at --out', async () => {
    await refused('cut.dcm', seg().subarray(0, seg().length - 1000), /truncated/);
    await refused('head.dcm', seg().subarray(0, 2000), /truncated|past the end of the file/);
    await refused('noise.dcm', new Uint8Array(4096).fill(7), /not a DICOM file/);
    await refused(
      'sr-as-seg.dcm',
      file('sr.dcm'),
      /^not a DICOM Segmentation: its SOP class is 1\.2\.840\.10008\.5\.1\.4\.1\.1\.88\.33 \(SR\)/,
    );
  });

  it('another study or frame of reference; a frame 0.3 voxel off the slices; another matrix', async () => {
    const frame = (ds: Record<string, unknown>) => (ds.FrameOfReferenceUID = '1.2.3.5');
    await refusedOnCine(
      'frame.dcm',
      editSeg(seg(), frame),
      new RegExp(
        `^a SEG of another frame of reference: its FrameOfReferenceUID is 1\\.2\\.3\\.5, the MR's ${uid(CINE.frameOfReferenceUid)}$`,
      ),
    );
    const other = (ds: Record<string, unknown>) => (ds.StudyInstanceUID = '1.2.3.4');
    await refusedOnCine(
      'study.dcm',
      editSeg(seg(), other),
      new RegExp(
        `^a SEG of another study: its StudyInstanceUID is 1\\.2\\.3\\.4, the MR's ${uid(STUDY)}$`,
      ),
    );
    const dx = study.manifest.grids.mr!.spacing[0];
    await refusedOnCine(
      'moved.dcm',
      editSeg(seg(), moveFrame(4, 0.3 * dx)),
      /^frame 5 \(segment 1, at .* mm\) is not on the MR grid: its pixel \(0, 0\) lies 0\.30 voxel from the MR's \(slice \d+; 0\.05 allowed\)$/,
    );
    const rows = (ds: Record<string, unknown>) => (ds.Rows = Number(ds.Rows) - 1);
    await refusedOnCine(
      'rows.dcm',
      editSeg(seg(), rows),
      /^its frames are \d+×\d+ pixels, the MR's slices/,
    );
  });
});

describe('the SR read back', () => {
  it("gives the plan's numbers per phase, the device and the observer, to 0.01 mm", () => {
    const sr = readPlanSr(file('sr.dcm'));
    expect(sr.observer).toBe(AUTHOR);
    expect(sr.phases).toHaveLength(input.plan.phases.length);
    const close = (got: number | null, want: number | null, what: string) => {
      if (want === null || !Number.isFinite(want)) return expect(got, what).toBeNull();
      expect(Math.abs(got! - want), `${what}: ${got} for ${want}`).toBeLessThanOrEqual(
        0.005 + 1e-9,
      );
    };
    input.plan.phases.forEach((p, k) => {
      const got = sr.phases[k]!;
      const ms = (input.study.phaseTimes[k]! * 60_000) / input.study.heartRateBpm;
      close(got.triggerDelayMs, ms, `phase ${k + 1} delay`);
      if (!p.ok || !got.measured) throw new Error(`phase ${k + 1}: not measured`);
      close(got.maxDiameterMm, p.maxDiameterMm, 'max diameter');
      close(got.minDiameterMm, p.minDiameterMm, 'min diameter');
      close(got.areaMm2, p.areaMm2, 'area');
      for (const r of RIMS) close(got.rimsMm[r.id], p.rimsMm[r.id], `${r.name} rim`);
      close(got.septalLengthMm, p.septalLengthMm, 'septal length');
      expect(got.trackingId).toBe(
        `MR phase ${k + 1} of ${sr.phases.length} (${decimal(ms, 1)} ms)`,
      );
    });
    const d = input.device;
    expect(sr.device).toMatchObject({ model: d.model, family: 'Amplatzer Septal Occluder' });
    close(sr.device!.waistMm, d.waistMm, 'waist');
    close(sr.device!.laDiscMm, d.laDiscMm, 'LA disc');
    close(sr.device!.raDiscMm, d.raDiscMm, 'RA disc');
    expect(sr.device!.warnings).toEqual(input.fit.warnings.map((w) => `${w.severity}: ${w.text}`));
    expect(() => readPlanSr(file('seg.dcm'), 'seg.dcm')).toThrow(
      /^seg\.dcm: not a Comprehensive SR/,
    );
  });
});

describe('a SEG series from a PACS', () => {
  const missing = orthancMissing();
  it('imports with the cine, the SEG its masks (--series names both)', async (ctx) => {
    ctx.skip(!!missing, missing ?? '');
    const pacs = await startOrthanc();
    try {
      const seeded = [...dicomFiles(cine), put('pacs-seg.dcm', file('seg.dcm'))];
      expect(await pacs.seed(seeded)).toBe(seeded.length);
      const segSeries = files.find((f) => f.name === 'seg.dcm')!.seriesInstanceUid;
      const out = join(dir, 'from-pacs');
      const r = await importFromDicomWeb({
        server: { url: pacs.dicomWeb },
        study: STUDY,
        series: [CINE.seriesUid, segSeries],
        out,
        label: 'from PACS',
      });
      expect(r.retrieved.map((x) => x.role)).toEqual(['mr', 'labels']);
      const wrong = await wrongAt50(await openStudy(dirSource(out)), study);
      expect(allZero(wrong), JSON.stringify(wrong)).toBe(true);
    } finally {
      await pacs.stop();
    }
  }, 60_000);
});
