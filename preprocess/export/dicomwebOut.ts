/**
 * DICOMweb out (issue 32): what the export asks of the PACS — the study's patient and study
 * modules read back (QIDO-RS `studies?StudyInstanceUID=…` with includefield: the package never
 * holds them), the source series' instances (WADO-RS metadata: SOP class, position, trigger
 * time, for the SEG's per-frame references and the evidence), and STOW-RS of the new objects
 * (one `multipart/related; type="application/dicom"` request). The same client core as the
 * import (import/dicomweb.ts: credentials in the header only, every failure a DicomWebError
 * naming the redacted server, what was asked and the cause). Portable: fetch only.
 */
import {
  DicomWebError,
  first,
  qido,
  seriesPath,
  queryValue,
  redactUrl,
  request,
  text,
  type DicomJson,
  type DicomWebServer,
} from '../import/dicomweb.ts';
import {
  randomUuidHex,
  PATIENT_KEYWORDS,
  STUDY_KEYWORDS,
  type SourceInstance,
  type StudyModules,
} from './dicomDataset.ts';

/** The tags of the modules copied from the PACS, by keyword. */
const TAGS: Record<(typeof PATIENT_KEYWORDS)[number] | (typeof STUDY_KEYWORDS)[number], string> = {
  PatientName: '00100010',
  PatientID: '00100020',
  IssuerOfPatientID: '00100021',
  PatientBirthDate: '00100030',
  PatientSex: '00100040',
  StudyDate: '00080020',
  StudyTime: '00080030',
  ReferringPhysicianName: '00080090',
  StudyID: '00200010',
  AccessionNumber: '00080050',
  StudyDescription: '00081030',
};

/** QIDO-RS: the study's patient and general study modules, as the PACS holds them. */
export async function readStudyModules(
  server: DicomWebServer,
  studyInstanceUid: string,
): Promise<StudyModules> {
  const what = `study ${studyInstanceUid}`;
  const fields = Object.values(TAGS).map((t) => `includefield=${t}`);
  const rows = await qido(
    server,
    `/studies?StudyInstanceUID=${queryValue(studyInstanceUid)}&${fields.join('&')}`,
    what,
  );
  const row = rows.find((r) => text(r, '0020000D') === studyInstanceUid);
  if (!row)
    throw new DicomWebError(
      redactUrl(server.url),
      what,
      'not on the server (its study search is empty): the plan goes into the study it was imported from',
    );
  const pick = (keys: readonly (keyof typeof TAGS)[]) =>
    Object.fromEntries(keys.map((k) => [k, text(row, TAGS[k])]).filter(([, v]) => v !== ''));
  return { studyInstanceUid, patient: pick(PATIENT_KEYWORDS), study: pick(STUDY_KEYWORDS) };
}

const numbers = (o: DicomJson, tag: string): number[] | null => {
  const v = o[tag]?.Value;
  return v?.length ? v.map(Number) : null;
};

/** WADO-RS metadata: each instance of the source series (class, UID, position, trigger time). */
export async function seriesInstances(
  server: DicomWebServer,
  study: string,
  series: string,
): Promise<SourceInstance[]> {
  const rows = await qido(
    server,
    `${seriesPath(study, series)}/metadata`,
    `the metadata of series ${series}`,
  );
  return rows.map((r) => {
    const trigger = Number(first(r, '00181060'));
    return {
      classUid: text(r, '00080016'),
      instanceUid: text(r, '00080018'),
      position: numbers(r, '00200032'),
      triggerTimeMs:
        first(r, '00181060') !== undefined && Number.isFinite(trigger) ? trigger : null,
      frames: Number(first(r, '00280008') ?? 1) || 1,
      rows: Number(first(r, '00280010')) || null,
      columns: Number(first(r, '00280011')) || null,
    };
  });
}

/**
 * What the export reads of the source study, in one: its modules (QIDO-RS), then the source
 * series' instances (WADO-RS metadata). The page calls it in the browser build, main for the
 * desktop's page (`pacs:source`).
 */
export async function readExportSource(
  server: DicomWebServer,
  study: string,
  series: string,
): Promise<{ modules: StudyModules; instances: SourceInstance[] }> {
  const modules = await readStudyModules(server, study);
  return { modules, instances: await seriesInstances(server, study, series) };
}

/** One multipart/related body of Part 10 files, and its content type. */
function multipart(files: readonly Uint8Array[]): {
  body: Uint8Array<ArrayBuffer>;
  contentType: string;
} {
  const boundary = `atrium-${randomUuidHex()}`;
  const enc = new TextEncoder();
  const head = enc.encode(`--${boundary}\r\nContent-Type: application/dicom\r\n\r\n`);
  const sep = enc.encode('\r\n');
  const tail = enc.encode(`--${boundary}--\r\n`);
  const size = files.reduce((n, f) => n + head.length + f.length + sep.length, tail.length);
  const body = new Uint8Array(size);
  let at = 0;
  for (const f of files)
    for (const part of [head, f, sep]) {
      body.set(part, at);
      at += part.length;
    }
  body.set(tail, at);
  return { body, contentType: `multipart/related; type="application/dicom"; boundary=${boundary}` };
}

/**
 * STOW-RS: the files stored in one request to `studies/{study}`. Resolves when the server
 * confirms every SOP instance; refused by name when it answers an error, lists a failure, or
 * leaves one out.
 */
export async function storeInstances(
  server: DicomWebServer,
  study: string,
  files: readonly { name: string; bytes: Uint8Array; sopInstanceUid: string }[],
): Promise<void> {
  const what = `storing ${files.map((f) => f.name).join(', ')} in study ${study}`;
  const name = redactUrl(server.url);
  const r = await request(
    server,
    `/studies/${encodeURIComponent(study)}`,
    'application/dicom+json',
    what,
    multipart(files.map((f) => f.bytes)),
  );
  const body = await r.text();
  let json: unknown = null;
  try {
    json = body.trim() ? JSON.parse(body) : null;
  } catch {
    throw new DicomWebError(name, what, `the answer (${r.status}) is not valid JSON`);
  }
  const answer = (Array.isArray(json) ? json[0] : json) as DicomJson | null;
  const seq = (tag: string) => (answer?.[tag]?.Value ?? []) as DicomJson[];
  const failed = seq('00081198').map(
    (f) => `${text(f, '00081155') || '?'} (failure reason ${text(f, '00081197') || '?'})`,
  );
  if (failed.length)
    throw new DicomWebError(name, what, `the server refused ${failed.join(', ')}`, r.status);
  const stored = new Set(seq('00081199').map((s) => text(s, '00081155')));
  const missing = files.filter((f) => !stored.has(f.sopInstanceUid)).map((f) => f.name);
  if (missing.length)
    throw new DicomWebError(
      name,
      what,
      `the server did not confirm ${missing.join(', ')} (answered ${r.status})`,
      r.status,
    );
}
