/**
 * The plan out as DICOM (issue 32, part 4), against a real PACS (Debian's Orthanc,
 * tests/support/orthanc.ts) and read back by an independent reader (dcmtk's dsrdump and
 * dcmdump) and by dcmjs.
 *
 * The study: the small phantom (masks and a defect the planner measures), its MR written as a
 * DICOM cine with a patient's name and ID, seeded into Orthanc and imported back over DICOMweb
 * (tests/support/pacsStudy.ts) — so the package gets the `source` block of a real import, on
 * the phantom's own grid (checked), and the phantom's masks. The plan is the planner's, run
 * here in Node (app/shared/plan is pure; the CLI takes the same ReportInput from the app in
 * headless Chromium, whose planner runs the same code), and the PDF is a small one of our own
 * (the CLI's is Chromium's print of the report). The SR's dump is checked by
 * tests/support/srDump.ts, as the app's Send Plan to PACS… test (e2e/sendPlan.test.ts) checks
 * the SR the page sent.
 */
import { readdirSync, readFileSync, rmSync } from 'node:fs';
import { createServer, type IncomingMessage, type Server } from 'node:http';
import { join } from 'node:path';
import type { NaturalDataset } from 'dcmjs';
import { afterAll, beforeAll, beforeEach, describe, expect, it } from 'vitest';
import type { Study } from '../../app/shared/study/reader.ts';
import { invertAffine, transformPoint } from '../../app/shared/math/mat4.ts';
import { MASK_CHANNELS } from '../../app/shared/schema/channels.ts';
import { searchSeries, type DicomWebServer } from '../../preprocess/import/dicomweb.ts';
import { buildPlanExport, exportContext } from '../../preprocess/export/exportPlan.ts';
import { exportPlan, StowError, type ExportResult } from '../../preprocess/export/nodeExport.ts';
import { runCli } from '../support/cli.ts';
import { tempDir } from '../support/importFixtures.ts';
import { orthancMissing, startOrthanc, type OrthancProcess } from '../support/orthanc.ts';
import { PACS_PHANTOM, phantomFromPacs } from '../support/pacsStudy.ts';
import { freePort } from '../support/redis.ts';
import { dcmtkMissing, expectSrDump, runDcmtk as run } from '../support/srDump.ts';
import { cineInstanceUid } from '../support/studyCine.ts';
import { planReportInput, tinyPdf } from '../support/planInput.ts';
import { readDicom, segOf } from '../support/segVariants.ts';

const { studyUid: STUDY, patient: PATIENT, cine: CINE } = PACS_PHANTOM;
const AUTHOR = 'Ada Lovelace';

const missing = orthancMissing() ?? dcmtkMissing();
const { dir, remove } = tempDir();
let pacs: OrthancProcess | null = null;
let study: Study; // the phantom with the import's source block
let plain: Study; // the phantom as written: no source
let exported: ExportResult;
let contextWarnings: string[] = [];
const pdf = tinyPdf();
const out = join(dir, 'out');
const server = (): DicomWebServer => ({ url: pacs!.dicomWeb });

const fileOf = (name: string) => exported.files.find((f) => f.name === name)!;
type Seq = NaturalDataset[];

beforeAll(async () => {
  if (missing) return;
  pacs = await startOrthanc();
  ({ plain, study } = await phantomFromPacs(pacs, {
    work: dir,
    out: join(dir, 'with-source'),
  }));
  const { ctx, warnings } = await exportContext(study, server());
  contextWarnings = warnings;
  const input = await planReportInput(study, AUTHOR);
  exported = await exportPlan({ study, report: input, pdf, ctx, out, server: server() });
}, 300_000);
afterAll(async () => {
  await pacs?.stop();
  remove();
});
beforeEach((ctx) => ctx.skip(!!missing, missing ?? ''));

describe('the plan to a real PACS as SR, SEG and Encapsulated PDF', () => {
  it('STOW puts three new series into the source study, and QIDO finds them', async () => {
    expect(contextWarnings).toEqual([]);
    expect(exported).toMatchObject({ sent: true, folder: out, warnings: [] });
    expect(readdirSync(out).sort()).toEqual(['report.dcm', 'seg.dcm', 'sr.dcm']);
    const series = await searchSeries(server(), STUDY);
    for (const f of exported.files) {
      const hit = series.find((s) => s.seriesInstanceUid === f.seriesInstanceUid);
      expect(hit, f.name).toMatchObject({ modality: f.modality, instances: 1 });
      expect(readDicom(f.bytes).StudyInstanceUID).toBe(STUDY);
    }
    expect(exported.files.map((f) => f.modality)).toEqual(['SR', 'SEG', 'DOC']);
    // New UIDs under 2.25 (UUID-derived), all distinct, none over 64 characters.
    const uids = exported.files.flatMap((f) => [f.seriesInstanceUid, f.sopInstanceUid]);
    for (const u of uids) expect(u).toMatch(/^2\.25\.[1-9]\d{0,38}$/);
    expect(new Set(uids).size).toBe(6);
  });

  it('dsrdump reads the SR: each phase, its diameters, area, rims by name; the device; the warnings; the observer', async () => {
    const input = await planReportInput(study, AUTHOR);
    expect(input.fit.warnings.length).toBeGreaterThan(0); // the phantom's thin posterior rim
    await expectSrDump(join(out, 'sr.dcm'), input, {
      patientName: PATIENT.name,
      patientId: PATIENT.id,
      author: AUTHOR,
    });
    // Its evidence: every instance of the source MR series.
    const sr = readDicom(fileOf('sr.dcm').bytes);
    const [ev] = sr.CurrentRequestedProcedureEvidenceSequence as Seq;
    const [refSeries] = ev!.ReferencedSeriesSequence as Seq;
    expect(refSeries!.SeriesInstanceUID).toBe(CINE.seriesUid);
    const refs = (refSeries!.ReferencedSOPSequence as Seq).map((x) => x.ReferencedSOPInstanceUID);
    expect(refs.sort()).toEqual(study.manifest.source!.series[0]!.sopInstanceUids);
  });

  it('dcmdump reads the SEG; its frames decode back to the masks at 50 %, voxel for voxel, each from its MR image', async () => {
    const dump = await run('dcmdump', ['-q', join(out, 'seg.dcm')]);
    expect(dump.stderr).toBe('');
    expect(dump.stdout).toContain('SegmentationStorage');
    const seg = readDicom(fileOf('seg.dcm').bytes);
    const m = study.manifest;
    const grid = m.grids.mr!;
    const [nx, ny, nz] = grid.dims;
    const phases = m.modalities.mr!.phaseTimes.length;
    expect(seg).toMatchObject({
      Modality: 'SEG',
      SegmentationType: 'BINARY',
      Rows: ny,
      Columns: nx,
    });
    expect(seg.FrameOfReferenceUID).toBe(CINE.frameOfReferenceUid);
    const shared = (seg.SharedFunctionalGroupsSequence as Seq)[0]!;
    const measures = (shared.PixelMeasuresSequence as Seq)[0]!;
    expect((measures.PixelSpacing as number[]).map(Number)).toEqual([
      grid.spacing[1],
      grid.spacing[0],
    ]);
    expect(Number(measures.SpacingBetweenSlices)).toBeCloseTo(grid.spacing[2], 6);
    const orientation = (shared.PlaneOrientationSequence as Seq)[0]!.ImageOrientationPatient;
    expect((orientation as number[]).map(Number)).toEqual([1, 0, 0, 0, 1, 0]);
    const segments = seg.SegmentSequence as Seq;
    expect(segments.map((s) => s.SegmentLabel)).toEqual(MASK_CHANNELS.map((c) => c.name));
    const types = segments.map((s) => (s.SegmentedPropertyTypeCodeSequence as Seq)[0]!.CodeValue);
    expect(types).toEqual(['LA-AORTA', '49848007', 'RA-RV']);
    // Decode by the importer's SEG reader (its bits, LSB first, frames back to back) into each
    // frame's (segment, phase, k) as the data set names them.
    const pixels = await (await segOf(fileOf('seg.dcm').bytes)).readFrames();
    const frames = seg.PerFrameFunctionalGroupsSequence as Seq;
    expect(Number(seg.NumberOfFrames)).toBe(frames.length);
    const inverse = invertAffine(grid.voxelToWorld);
    const decoded = new Map<string, Uint8Array>();
    frames.forEach((f, i) => {
      const [s, p1, k1] = (f.FrameContentSequence as Seq)[0]!.DimensionIndexValues as number[];
      const pos = (f.PlanePositionSequence as Seq)[0]!.ImagePositionPatient as number[];
      const [vi, vj, vk] = transformPoint(inverse, pos.map(Number) as [number, number, number]);
      expect([vi, vj, vk].map((v) => +v.toFixed(4))).toEqual([0, 0, k1! - 1]);
      expect((f.SegmentIdentificationSequence as Seq)[0]!.ReferencedSegmentNumber).toBe(s);
      const source = ((f.DerivationImageSequence as Seq)[0]!.SourceImageSequence as Seq)[0]!;
      expect(source.ReferencedSOPInstanceUID).toBe(cineInstanceUid(CINE, phases, k1! - 1, p1! - 1));
      expect(source.SpatialLocationsPreserved).toBe('YES');
      const key = `${s! - 1}/${p1! - 1}`;
      const vol = decoded.get(key) ?? new Uint8Array(nx * ny * nz);
      decoded.set(key, vol);
      vol.set(pixels(i), (k1! - 1) * nx * ny);
    });
    let voxels = 0;
    for (const [s, c] of MASK_CHANNELS.entries())
      for (let p = 0; p < phases; p++) {
        const mask = await study.loadChunk(c.id, p);
        const vol = decoded.get(`${s}/${p}`) ?? new Uint8Array(mask.length);
        let wrong = 0;
        mask.forEach((v, i) => {
          if ((v >= 128 ? 255 : 0) !== vol[i]) wrong++;
          voxels += +(vol[i]! > 0);
        });
        expect(wrong, `${c.id} phase ${p + 1}`).toBe(0);
      }
    expect(voxels).toBeGreaterThan(10_000);
  });

  it('report.dcm holds the PDF bytes exactly', async () => {
    expect((await run('dcmdump', ['-q', join(out, 'report.dcm')])).stderr).toBe('');
    const doc = readDicom(readFileSync(join(out, 'report.dcm')));
    expect(doc).toMatchObject({
      Modality: 'DOC',
      MIMETypeOfEncapsulatedDocument: 'application/pdf',
    });
    expect(doc.EncapsulatedDocumentLength).toBe(pdf.length);
    const bytes = new Uint8Array((doc.EncapsulatedDocument as ArrayBuffer[])[0]!);
    expect(pdf.length % 2).toBe(1); // so the padding to an even length is exercised
    expect(Buffer.from(bytes.subarray(0, pdf.length)).equals(Buffer.from(pdf))).toBe(true);
  });

  it("the patient's name and ID from the PACS are in every object and in no package file", () => {
    for (const f of exported.files) {
      const ds = readDicom(f.bytes);
      expect(ds.PatientName, f.name).toEqual([{ Alphabetic: PATIENT.name }]);
      expect(ds.PatientID, f.name).toBe(PATIENT.id);
    }
    const files = (d: string): string[] =>
      readdirSync(d, { withFileTypes: true }).flatMap((e) =>
        e.isDirectory() ? files(join(d, e.name)) : [join(d, e.name)],
      );
    for (const f of [...files(study.location), ...files(join(dir, 'imported'))]) {
      const bytes = readFileSync(f);
      for (const phi of ['ROE', PATIENT.id])
        expect(bytes.includes(phi), `${f}: ${phi}`).toBe(false);
    }
  });
});

describe('export failures: a clear message, nothing lost', () => {
  let fake: Server | null = null;
  let answer: (req: IncomingMessage, body: Buffer) => [number, string, string] = () => [
    500,
    'text/plain',
    'disk full',
  ];
  let seen: { url: string; type: string; auth: string; bytes: number } | null = null;
  afterAll(() => new Promise<void>((ok) => (fake ? fake.close(() => ok()) : ok())));
  async function fakeUrl() {
    fake ??= createServer((req, res) => {
      const chunks: Buffer[] = [];
      req.on('data', (c: Buffer) => chunks.push(c));
      req.on('end', () => {
        const body = Buffer.concat(chunks);
        seen = {
          url: req.url ?? '',
          type: req.headers['content-type'] ?? '',
          auth: req.headers.authorization ?? '',
          bytes: body.length,
        };
        const [status, type, text] = answer(req, body);
        res.writeHead(status, { 'content-type': type }).end(text);
      });
    });
    if (!fake.listening) await new Promise<void>((ok) => fake!.listen(0, '127.0.0.1', ok));
    const a = fake.address();
    return `http://127.0.0.1:${typeof a === 'object' && a ? a.port : 0}/dicom-web`;
  }

  it('a STOW answered 500 keeps the files where it says, names the server, never the password', async () => {
    const url = await fakeUrl();
    const { ctx } = await exportContext(study, server());
    const report = await planReportInput(study, AUTHOR);
    const to = { url, credentials: { user: 'atrium', password: 's3cret' } };
    const e = await exportPlan({ study, report, pdf, ctx, server: to }).catch((x: unknown) => x);
    expect(e).toBeInstanceOf(StowError);
    const msg = (e as Error).message;
    expect(msg).toMatch(
      new RegExp(
        `^${esc(url)}: storing sr\\.dcm, seg\\.dcm, report\\.dcm in study ${esc(STUDY)}: the server failed \\(500\\): disk full; nothing is lost: the files are kept in \\S+$`,
      ),
    );
    expect(msg).not.toContain('s3cret');
    const kept = (e as StowError).folder;
    expect(msg.endsWith(kept)).toBe(true);
    expect(readdirSync(kept).sort()).toEqual(['report.dcm', 'seg.dcm', 'sr.dcm']);
    expect(readDicom(readFileSync(join(kept, 'sr.dcm'))).PatientID).toBe(PATIENT.id);
    rmSync(kept, { recursive: true });
    // What was sent: one multipart/related request of application/dicom parts, to the study.
    expect(seen!.url).toBe(`/dicom-web/studies/${STUDY}`);
    expect(seen!.type).toMatch(/^multipart\/related; type="application\/dicom"; boundary=atrium-/);
    expect(seen!.auth).toBe(`Basic ${Buffer.from('atrium:s3cret').toString('base64')}`);
    expect(seen!.bytes).toBeGreaterThan(
      exported.files.reduce((n, f) => n + f.bytes.length, 0) - 1000,
    );
    // A server that answers 200 but lists a failure: refused by name, the files kept.
    answer = () => [
      200,
      'application/dicom+json',
      JSON.stringify({
        '00081198': {
          vr: 'SQ',
          Value: [
            {
              '00081155': { vr: 'UI', Value: ['1.2.3'] },
              '00081197': { vr: 'US', Value: [0xa700] },
            },
          ],
        },
      }),
    ];
    const e2 = await exportPlan({ study, report, pdf, ctx, server: { url } }).catch(
      (x: unknown) => x,
    );
    expect((e2 as Error).message).toMatch(
      /the server refused 1\.2\.3 \(failure reason 42752\); nothing is lost/,
    );
    rmSync((e2 as StowError).folder, { recursive: true });
  });

  it('the command line: no PACS there exits 1 naming it, before any report is made', async () => {
    const port = await freePort();
    const url = `http://127.0.0.1:${port}/dicom-web`;
    const r = await runCli(
      'scripts/export.ts',
      ['--study', study.location, '--dicomweb', url, '--user', 'atrium'],
      { ATRIUM_DICOMWEB_PASSWORD: 's3cret' },
    );
    expect(r.code).toBe(1);
    expect(r.stderr).toContain(`error: ${url}: study ${STUDY}: connection refused`);
    expect(r.stderr).not.toContain('s3cret');
    const usage = await runCli('scripts/export.ts', ['--study', study.location]);
    expect(usage.code).toBe(1);
    expect(usage.stderr).toMatch(
      /give --out <folder> to write the files, --dicomweb <URL> to send them/,
    );
  });

  it('without a source (or without a PACS): a new study or an empty patient, and warnings', async () => {
    const none = await exportContext(plain, null);
    expect(none.warnings.join(' ')).toMatch(
      /no DICOM source .* new study with an empty patient module/,
    );
    const r = await buildPlanExport(plain, await planReportInput(plain, AUTHOR), pdf, none.ctx);
    const seg = readDicom(r.files.find((f) => f.name === 'seg.dcm')!.bytes);
    const sr = readDicom(r.files.find((f) => f.name === 'sr.dcm')!.bytes);
    expect(sr.StudyInstanceUID).toMatch(/^2\.25\./);
    expect(seg.StudyInstanceUID).toBe(sr.StudyInstanceUID);
    expect(sr.PatientName).toEqual([]); // present (type 2), empty
    expect(sr.CurrentRequestedProcedureEvidenceSequence).toBeUndefined();
    expect(
      (seg.PerFrameFunctionalGroupsSequence as Seq)[0]!.DerivationImageSequence,
    ).toBeUndefined();
    const offline = await exportContext(study, null);
    expect(offline.ctx.modules.studyInstanceUid).toBe(STUDY);
    expect(offline.warnings.join(' ')).toMatch(/no PACS to read the patient from \(--dicomweb\)/);
    await expect(
      buildPlanExport(study, await planReportInput(plain, AUTHOR), pdf, offline.ctx),
    ).rejects.toThrow(/the report was made of another study/);
  });
});

const esc = (s: string) => s.replace(/[.*+?^${}()|[\]\\]/g, '\\$&');
