/**
 * The plan as three DICOM objects in new series of the source study (issue 32): the SR of the
 * measurements, the SEG of the masks and the report's PDF. Two steps, so a PACS that refuses
 * (wrong credentials, a study it does not hold) is found before the slow report is made:
 *
 * - `exportContext`: where they go — the package's MR `source` block names the study; its
 *   patient and study modules are read back from the PACS (the package never holds them),
 *   with the series' instances for the references. Without a PACS, or without a source, the
 *   objects still come out, with the warnings saying what they lack.
 * - `buildPlanExport`: the three Part 10 files, from the study's masks and the report's input
 *   (the same input its HTML is written from) and PDF.
 *
 * Portable (the app's "Send Plan to PACS…" can call it); the Node side is nodeExport.ts.
 */
import type { NaturalDataset } from 'dcmjs';
import type { ReportInput } from '../../app/shared/plan/report.ts';
import { MASK_CHANNELS } from '../../app/shared/schema/channels.ts';
import type { Study } from '../../app/shared/study/reader.ts';
import { redactUrl, type DicomWebServer } from '../import/dicomweb.ts';
import {
  encodePart10,
  newStudyModules,
  newUid,
  triggerDelayMs,
  type ExportContext,
  type SeriesOf,
  type SourceInstance,
  type StudyModules,
} from './dicomDataset.ts';
import { readExportSource } from './dicomwebOut.ts';
import { buildEncapsulatedPdf } from './pdfDocument.ts';
import { buildSegmentation, type SegInput } from './segDocument.ts';
import { sourceFrameRefs } from './sourceFrames.ts';
import { buildMeasurementReport, reportAuthor } from './srDocument.ts';

export interface PlanFile {
  name: 'sr.dcm' | 'seg.dcm' | 'report.dcm';
  modality: SeriesOf['modality'];
  bytes: Uint8Array;
  seriesInstanceUid: string;
  sopInstanceUid: string;
}

/** Series numbers of the new series: high, so they sort after the scanner's. */
export const SERIES_NUMBERS = { SR: 9001, SEG: 9002, DOC: 9003 } as const;

/**
 * Who reads the source study for the export: a DICOMweb server called from here, or one reached
 * through another (the desktop's page asks main, which holds the credentials).
 */
export interface ExportSourceReader {
  /** The server, redacted (the warnings name it). */
  readonly name: string;
  readSource(
    study: string,
    series: string,
  ): Promise<{ modules: StudyModules; instances: SourceInstance[] }>;
}

/** Where the objects go: the source study's modules (from `server`), or a new study. */
export async function exportContext(
  study: Study,
  server: DicomWebServer | ExportSourceReader | null,
  now = new Date(),
): Promise<{ ctx: ExportContext; warnings: string[] }> {
  const src = study.manifest.source?.series.find((s) => s.role === 'mr');
  if (!src)
    return {
      ctx: { modules: newStudyModules(now), now, source: null },
      warnings: [
        'the package has no DICOM source (it was not imported from DICOM): the plan goes into a new study with an empty patient module — attach it to the patient in the PACS',
      ],
    };
  const source = {
    seriesInstanceUid: src.seriesInstanceUid,
    ...(src.frameOfReferenceUid ? { frameOfReferenceUid: src.frameOfReferenceUid } : {}),
  };
  const warnings: string[] = [];
  if (!src.frameOfReferenceUid)
    warnings.push('the source has no single FrameOfReferenceUID: the SEG gets a new one');
  if (!server) {
    warnings.push(
      `no PACS to read the patient from (--dicomweb): the objects keep study ${src.studyInstanceUid} with an empty patient module, and reference no source image`,
    );
    return {
      ctx: {
        modules: { studyInstanceUid: src.studyInstanceUid, patient: {}, study: {} },
        now,
        source: { ...source, instances: null },
      },
      warnings,
    };
  }
  const reader: ExportSourceReader =
    'url' in server
      ? {
          name: redactUrl(server.url),
          readSource: (st, se) => readExportSource(server, st, se),
        }
      : server;
  const { modules, instances: all } = await reader.readSource(
    src.studyInstanceUid,
    src.seriesInstanceUid,
  );
  const imported = new Set(src.sopInstanceUids);
  const instances = all.filter((i) => imported.has(i.instanceUid));
  if (instances.length < imported.size)
    warnings.push(
      `${imported.size - instances.length} of the ${imported.size} source instances are no longer on ${reader.name}: they are not referenced`,
    );
  return { ctx: { modules, now, source: { ...source, instances } }, warnings };
}

/** The SEG's input from the study: its MR grid, masks and phases; the source frames where they fit. */
function segInput(
  study: Study,
  report: ReportInput,
  ctx: ExportContext,
  warnings: string[],
): SegInput {
  const m = study.manifest;
  const mr = m.modalities.mr;
  if (!mr) throw new Error('the study has no MR: there is nothing to export');
  const grid = m.grids[mr.grid]!;
  let refs = null;
  if (ctx.source?.instances?.length) {
    const r = sourceFrameRefs(ctx.source.instances, grid, mr.phaseTimes.length);
    if ('problem' in r) warnings.push(`the SEG's frames name no source image: ${r.problem}`);
    else refs = r.refs;
  }
  const present = new Set(m.channels.map((c) => c.id));
  const channels = MASK_CHANNELS.map((c) => c.id).filter((id) => present.has(id));
  if (!channels.length) throw new Error('the study has no masks: there is no SEG to write');
  return {
    grid,
    triggerDelaysMs: mr.phaseTimes.map((t) => triggerDelayMs(t, m.heartRateBpm)),
    channels,
    load: (id, k) => study.loadChunk(id, k),
    refs,
    author: reportAuthor(report),
  };
}

const newSeries = (modality: SeriesOf['modality'], description: string): SeriesOf => ({
  modality,
  uid: newUid(),
  number: SERIES_NUMBERS[modality],
  description,
});

/** One object as a file: a new SOP instance in `series`, encoded. */
async function planFile(
  name: PlanFile['name'],
  series: SeriesOf,
  build: (uid: string) => NaturalDataset | Promise<NaturalDataset>,
): Promise<PlanFile> {
  const sopInstanceUid = newUid();
  const bytes = encodePart10(await build(sopInstanceUid));
  return { name, modality: series.modality, bytes, seriesInstanceUid: series.uid, sopInstanceUid };
}

/** The three files: SR, SEG, Encapsulated PDF. */
export async function buildPlanExport(
  study: Study,
  report: ReportInput,
  pdf: Uint8Array,
  ctx: ExportContext,
): Promise<{ files: PlanFile[]; warnings: string[] }> {
  if (report.study.checksum !== study.identity.id)
    throw new Error(
      `the report was made of another study (${report.study.checksum.slice(0, 12)}…, this package is ${study.identity.id.slice(0, 12)}…)`,
    );
  const warnings: string[] = [];
  const seg = segInput(study, report, ctx, warnings);
  const [srSeries, segSeries, docSeries] = [
    newSeries('SR', 'ASD closure plan: measurements (Atrium)'),
    newSeries('SEG', 'Chamber masks, every phase (Atrium)'),
    newSeries('DOC', 'ASD closure plan report (Atrium)'),
  ];
  const files = [
    await planFile('sr.dcm', srSeries, (uid) => buildMeasurementReport(report, ctx, srSeries, uid)),
    await planFile('seg.dcm', segSeries, (uid) => buildSegmentation(seg, ctx, segSeries, uid)),
    await planFile('report.dcm', docSeries, (uid) =>
      buildEncapsulatedPdf(pdf, ctx, docSeries, uid),
    ),
  ];
  return { files, warnings };
}
