/**
 * DICOMweb in (issue 32): QIDO-RS search of studies and of a study's series, WADO-RS retrieve
 * of a series' instances as a stream of parts. Portable (fetch, streams, TextDecoder): the
 * Node side (nodeDicomweb.ts) writes the parts to a folder and hands it to the importer; the
 * app's import worker can call the same functions.
 *
 * Why fetch and our own multipart reader, not dicomweb-client (0.11.3, the OHIF project's):
 * it is built on XMLHttpRequest, which Node 20 lacks (`new XMLHttpRequest()` throws
 * ReferenceError there, checked), and its retrieve resolves with every instance of a series in
 * memory at once — no stream to disk, no per-instance progress. With a polyfill it would still
 * buffer hundreds of MB; multipart.ts is ~170 lines and tested against Orthanc and broken bodies.
 *
 * The server, its credentials, one request and its failures: dicomwebRequest.ts (re-exported
 * here, the one door the importer, the app and the export use).
 */
import type { PacsSeries, PacsStudy, PacsStudyQuery } from '../../app/shared/pacsContract.ts';
import { boundaryOf, contentTypeParam, MultipartError, readMultipart } from './multipart.ts';
import {
  DicomWebError,
  networkProblem,
  redactUrl,
  request,
  seconds,
  waitMs,
  type DicomWebServer,
} from './dicomwebRequest.ts';

export {
  DicomWebError,
  redactUrl,
  request,
  type Credentials,
  type DicomWebServer,
} from './dicomwebRequest.ts';

// ---- QIDO-RS ----

/** A series' path under the base URL (QIDO-RS, WADO-RS and its metadata add to it). */
export const seriesPath = (study: string, series: string): string =>
  `/studies/${encodeURIComponent(study)}/series/${encodeURIComponent(series)}`;

/** A DICOM JSON data set (PS3.18 F.2), and its first value or text of a tag. */
export type DicomJson = Record<string, { vr?: string; Value?: unknown[] }>;
export const first = (o: DicomJson, tag: string): unknown => o[tag]?.Value?.[0];
export const text = (o: DicomJson, tag: string): string => {
  const v = first(o, tag);
  if (v && typeof v === 'object' && 'Alphabetic' in v)
    return String((v as { Alphabetic: unknown }).Alphabetic);
  return v === undefined || v === null ? '' : String(v);
};
const count = (o: DicomJson, tag: string): number | null => {
  const n = Number(first(o, tag));
  return Number.isFinite(n) ? n : null;
};

/** A QIDO-RS (or metadata) GET answered with a list of DICOM JSON data sets. */
export async function qido(
  server: DicomWebServer,
  path: string,
  what: string,
): Promise<DicomJson[]> {
  const r = await request(server, path, 'application/dicom+json', what);
  const type = r.headers.get('content-type') ?? '';
  const body = await r.text();
  // An empty answer (204, or 200 with no body) is an empty result, as PS3.18 allows.
  if (!body.trim()) return [];
  if (!/^application\/(dicom\+)?json/i.test(type))
    throw new DicomWebError(
      redactUrl(server.url),
      what,
      `the server answered ${type || 'no content type'}, not application/dicom+json`,
    );
  let json: unknown;
  try {
    json = JSON.parse(body);
  } catch {
    throw new DicomWebError(redactUrl(server.url), what, 'the answer is not valid JSON');
  }
  if (!Array.isArray(json))
    throw new DicomWebError(redactUrl(server.url), what, 'the answer is not a list of data sets');
  return json as DicomJson[];
}

/**
 * A query value percent-encoded where it must be, and the characters a query may hold as they
 * are (`^` the name separator, `?` the DICOM wildcard) left raw, as a browser's URL parser
 * leaves them: Orthanc 1.10's QIDO-RS does not decode escapes in a value, so "DOE%5EJANE"
 * matches nothing there while "DOE^JANE" matches (checked against it).
 */
export const queryValue = (v: string) =>
  encodeURIComponent(v).replace(/%5E/g, '^').replace(/%3F/g, '?');

/** A study search, a study as it lists it, a series (the IPC contract's shapes, written once). */
export type StudyQuery = PacsStudyQuery;
export type StudyHit = PacsStudy;
export type SeriesHit = PacsSeries;

/** QIDO-RS: the studies matching `q`. */
export async function searchStudies(
  server: DicomWebServer,
  q: StudyQuery = {},
): Promise<StudyHit[]> {
  const p: [string, string][] = [];
  if (q.patientName) p.push(['PatientName', q.patientName]);
  if (q.patientId) p.push(['PatientID', q.patientId]);
  if (q.studyDate) p.push(['StudyDate', q.studyDate]);
  if (q.modality) p.push(['ModalitiesInStudy', q.modality]);
  if (q.description) p.push(['StudyDescription', q.description]);
  if (q.limit) p.push(['limit', String(q.limit)]);
  for (const f of ['00081030', '00080061', '00201206', '00201208']) p.push(['includefield', f]);
  const query = p.map(([k, v]) => `${k}=${queryValue(v)}`).join('&');
  const rows = await qido(server, `/studies?${query}`, 'the study search');
  return rows.map((o) => ({
    studyInstanceUid: text(o, '0020000D'),
    patientName: text(o, '00100010'),
    patientId: text(o, '00100020'),
    studyDate: text(o, '00080020'),
    description: text(o, '00081030'),
    modalities: (o['00080061']?.Value ?? []).map(String),
    series: count(o, '00201206'),
    instances: count(o, '00201208'),
  }));
}

/** QIDO-RS: a study's series, in series-number order; `frames` counts each series' frames. */
export async function searchSeries(
  server: DicomWebServer,
  study: string,
  o: { frames?: boolean } = {},
): Promise<SeriesHit[]> {
  const what = `the series of study ${study}`;
  const rows = await qido(
    server,
    `/studies/${encodeURIComponent(study)}/series?includefield=0008103E&includefield=00201209`,
    what,
  );
  const out: SeriesHit[] = rows.map((r) => ({
    seriesInstanceUid: text(r, '0020000E'),
    modality: text(r, '00080060'),
    number: count(r, '00200011'),
    description: text(r, '0008103E'),
    instances: count(r, '00201209'),
    frames: null,
  }));
  if (o.frames)
    for (const s of out) {
      const inst = await qido(
        server,
        `${seriesPath(study, s.seriesInstanceUid)}/instances?includefield=00280008`,
        `the instances of series ${s.seriesInstanceUid}`,
      );
      s.frames = inst.reduce((a, i) => a + (count(i, '00280008') ?? 1), 0);
    }
  return out.sort((a, b) => (a.number ?? 1e9) - (b.number ?? 1e9));
}

// ---- WADO-RS ----

export interface RetrieveProgress {
  instances: number;
  /** From the search, when known. */
  of: number | null;
  bytes: number;
}

/** Where a retrieve's instances go, one at a time, as their bytes arrive. */
export interface InstanceSink {
  begin(index: number): void | Promise<void>;
  data(bytes: Uint8Array): void | Promise<void>;
  end(): void | Promise<void>;
}

const DICOM_PART = 'application/dicom';

/** The next chunk, or null when none came within `ms` (the stream is then cancelled). */
async function readWithin(
  reader: ReadableStreamDefaultReader<Uint8Array>,
  ms: number,
): Promise<ReadableStreamReadResult<Uint8Array> | null> {
  let timer: ReturnType<typeof setTimeout> | undefined;
  const stalled = new Promise<null>((ok) => (timer = setTimeout(() => ok(null), ms)));
  try {
    const x = await Promise.race([reader.read(), stalled]);
    if (!x) void reader.cancel().catch(() => undefined);
    return x;
  } finally {
    clearTimeout(timer);
  }
}

/**
 * WADO-RS: every instance of a series, as Part 10 files, streamed into `sink`. Refused by name:
 * an answer that is not `multipart/related; type="application/dicom"`, a part of another type,
 * a body cut short, no instance at all.
 */
export async function retrieveSeries(
  server: DicomWebServer,
  study: string,
  series: string,
  sink: InstanceSink,
  o: {
    expected?: number | null;
    onProgress?: (p: RetrieveProgress) => void;
    /** One instance of the series only (its SOPInstanceUID): a resumed retrieve's request. */
    instance?: string;
  } = {},
): Promise<number> {
  const what = o.instance ? `instance ${o.instance} of series ${series}` : `series ${series}`;
  const name = redactUrl(server.url);
  const one = o.instance ? `/instances/${encodeURIComponent(o.instance)}` : '';
  const r = await request(
    server,
    `${seriesPath(study, series)}${one}`,
    // transfer-syntax=* lets the server send what it stores (no transcoding on the way).
    `multipart/related; type="${DICOM_PART}"; transfer-syntax=*`,
    what,
  );
  const type = r.headers.get('content-type') ?? '';
  const boundary = boundaryOf(type);
  const partType = contentTypeParam(type, 'type');
  if (!/^multipart\/related\b/i.test(type) || !boundary || (partType && partType !== DICOM_PART))
    throw new DicomWebError(
      name,
      what,
      `the server answered "${type.slice(0, 100) || 'no content type'}", not multipart/related; type="${DICOM_PART}"`,
    );
  if (!r.body) throw new DicomWebError(name, what, 'the answer has no body');
  let bytes = 0,
    done = 0;
  const progress = () => o.onProgress?.({ instances: done, of: o.expected ?? null, bytes });
  const reader = r.body.getReader();
  const chunks: AsyncIterable<Uint8Array> = {
    async *[Symbol.asyncIterator]() {
      for (;;) {
        let x: ReadableStreamReadResult<Uint8Array> | null;
        try {
          x = await readWithin(reader, waitMs(server));
        } catch (e) {
          throw new DicomWebError(
            name,
            what,
            `the connection broke after ${bytes} bytes, ${done} instance(s) (${networkProblem(e)})`,
          );
        }
        if (!x)
          throw new DicomWebError(
            name,
            what,
            `no data for ${seconds(waitMs(server))} after ${bytes} bytes, ${done} instance(s)`,
          );
        if (x.done) return;
        bytes += x.value.length;
        yield x.value;
      }
    },
  };
  let n: number;
  try {
    n = await readMultipart(chunks, boundary, {
      begin: async (headers, index) => {
        const t = (headers.get('content-type') ?? DICOM_PART).split(';')[0]!.trim().toLowerCase();
        if (t !== DICOM_PART)
          throw new MultipartError(`part ${index + 1} is ${t}, not ${DICOM_PART}`);
        await sink.begin(index);
      },
      data: (b) => sink.data(b),
      end: async () => {
        await sink.end();
        done++;
        progress();
      },
    });
  } catch (e) {
    // Stop the transfer rather than leave the rest of a refused body streaming in.
    await reader.cancel().catch(() => {});
    if (e instanceof MultipartError) throw new DicomWebError(name, what, e.message);
    throw e;
  }
  reader.releaseLock();
  if (!n) throw new DicomWebError(name, what, 'the server sent no instance');
  return n;
}
