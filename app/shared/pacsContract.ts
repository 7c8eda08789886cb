/**
 * Open from PACS and Send Plan to PACS… in the desktop app (issue 32): the IPC contract's types
 * and argument checks for the `pacs:*` channels (ipc.ts lists the channels). The page's Content-Security-Policy allows
 * `connect-src 'self'` only, so main speaks DICOMweb for it; the page names a server by its URL
 * and main looks its credentials up there — they go from the page to main once, when the user
 * enters them, and never come back. Every check refuses without echoing what it was given (a
 * URL may hold a password, a credential is one). Pure: used by app/main, app/preload and tests.
 */
import { IpcArgumentError } from './ipcError.ts';

/** A DICOMweb base URL, at most (a hospital's are well under 200 characters). */
export const MAX_SERVER_URL = 2048;
/** A DICOM UID as the PACS channels take it: digits and dots, at most 64 (PS3.5 §9.1). */
export const UID = /^[0-9.]{1,64}$/;
/** One text field of a study search (PN and LO values are 64 characters at most, PS3.5 §6.2). */
export const MAX_QUERY_FIELD = 64;
/** The most studies one search asks for. */
export const MAX_QUERY_LIMIT = 1000;
/** The series one import takes: the MR cine, an ultrasound series, a SEG. */
export const MAX_IMPORT_SERIES = 3;
/** A package's display label: the manifest's `label`, at most (study/schema.ts). */
export const MAX_LABEL = 128;
export const MAX_TOKEN = 8192;
export const MAX_USER = 256;
export const MAX_PASSWORD = 1024;

/** A bearer token, or a user and password (HTTP basic): the same shape as the importer's. */
export type PacsCredentials = { token: string } | { user: string; password: string };
/** Where main keeps credentials: the OS keychain (safeStorage), or its memory for this run only. */
export type PacsKeep = 'keychain' | 'session';

/** A server main holds credentials for, as the page may see it: never the secret. */
export interface PacsServerEntry {
  /** The server's URL, redacted (origin and path): the key the credentials are kept under. */
  server: string;
  kind: 'token' | 'basic';
  kept: PacsKeep;
}

/**
 * A study search (QIDO-RS): the shape the importer's DICOMweb client takes too
 * (preprocess/import/dicomweb.ts `StudyQuery`, written here once, where every layer reaches).
 */
export interface PacsStudyQuery {
  /** PatientName, DICOM wildcards allowed (`DOE^J*`). */
  patientName?: string;
  patientId?: string;
  /** StudyDate: YYYYMMDD or a range YYYYMMDD-YYYYMMDD (either end open). */
  studyDate?: string;
  /** ModalitiesInStudy (MR, US…). */
  modality?: string;
  /** StudyDescription, wildcards allowed. */
  description?: string;
  limit?: number;
}
const QUERY_TEXT = ['patientName', 'patientId', 'studyDate', 'modality', 'description'] as const;

/** A study as the search lists it (shown to the user; never written to a package): `StudyHit`. */
export interface PacsStudy {
  studyInstanceUid: string;
  patientName: string;
  patientId: string;
  studyDate: string;
  description: string;
  modalities: string[];
  series: number | null;
  instances: number | null;
}

/** A series of a study (the series browser's row): `SeriesHit`. */
export interface PacsSeries {
  seriesInstanceUid: string;
  modality: string;
  number: number | null;
  description: string;
  instances: number | null;
  /** Frames over all instances (a multi-frame file holds many); null when not asked for. */
  frames: number | null;
}

/**
 * How an import from the PACS ended: the package opened in the window, the user cancelled (the
 * import, or the choice of folder), another import is running. A failure rejects, naming the
 * server (redacted) and the series.
 */
export type PacsImportOutcome = 'opened' | 'not opened' | 'cancelled' | 'no folder' | 'busy';

/**
 * Send Plan to PACS… in the desktop app: what the export reads of the source study through main
 * (`pacs:source`) — its patient and general study modules, keyword → value, and the source
 * series' instances — in the shapes the export builds its objects from
 * (preprocess/export/dicomDataset.ts `StudyModules`, `SourceInstance`: written here once).
 */
export interface PacsStudyModules {
  studyInstanceUid: string;
  /** Keyword → value (PatientName, PatientID, PatientBirthDate, PatientSex, IssuerOfPatientID). */
  patient: Record<string, string>;
  /** StudyDate, StudyTime, ReferringPhysicianName, StudyID, AccessionNumber, StudyDescription. */
  study: Record<string, string>;
}
/** One instance of the source MR series, as its metadata (WADO-RS) describes it. */
export interface PacsSourceInstance {
  classUid: string;
  instanceUid: string;
  /** ImagePositionPatient (single-frame instances), LPS mm. */
  position: readonly number[] | null;
  triggerTimeMs: number | null;
  frames: number;
  /** Rows and Columns (null where the metadata leaves them out). */
  rows: number | null;
  columns: number | null;
}
export interface PacsExportSource {
  modules: PacsStudyModules;
  instances: PacsSourceInstance[];
}

/** The plan's objects as `pacs:store` takes them: the export's file names (exportPlan.ts). */
export const PLAN_FILE_NAMES = ['sr.dcm', 'seg.dcm', 'report.dcm'] as const;
/** One plan object, at most (the SEG of every phase's masks is the largest: a few MB). */
export const MAX_PLAN_FILE_BYTES = 64 * 1024 * 1024;
/** One object of the plan for STOW-RS: its name, its Part 10 bytes, its SOP Instance UID. */
export interface PacsPlanFile {
  name: (typeof PLAN_FILE_NAMES)[number];
  bytes: Uint8Array;
  sopInstanceUid: string;
}

/** An import's progress as main sends it to the page (File ▸ Import's and the PACS's). */
export interface ImportProgress {
  step: string;
  /** 0–1. */
  fraction: number;
}
export const IMPORT_PROGRESS_CHANNEL = 'import:progress';
/** The preload passes only this shape on. */
export const isImportProgress = (v: unknown): v is ImportProgress =>
  isPlain(v) &&
  Object.keys(v).length === 2 &&
  typeof v.step === 'string' &&
  v.step.length <= 200 &&
  typeof v.fraction === 'number' &&
  v.fraction >= 0 &&
  v.fraction <= 1;

// Typed as a declaration so that a call narrows like a throw (TS 3.7 assertion rules).
const fail: (problem: string) => never = (problem) => {
  throw new IpcArgumentError(problem);
};
/** A plain object as structured clone delivers one (no class, no prototype games). */
const isPlain = (v: unknown): v is Record<string, unknown> =>
  !!v && typeof v === 'object' && Object.getPrototypeOf(v) === Object.prototype;
// eslint-disable-next-line no-control-regex -- control characters are what it refuses
const CONTROL = /[\u0000-\u001f\u007f]/;
const keysAre = (v: Record<string, unknown>, keys: readonly string[]) => {
  const own = Object.keys(v).sort();
  return own.length === keys.length && own.every((k, i) => k === [...keys].sort()[i]);
};

/** The server key of a URL (origin and path, no trailing slash): as redactUrl writes it. */
export function serverKey(u: URL): string {
  return `${u.protocol}//${u.host}${u.pathname.replace(/\/+$/, '')}`;
}

/**
 * A DICOMweb base URL the page names: http(s), no user name or password in it (credentials are
 * stored for the server), no query or fragment, no space or control character. Returns it as
 * main keys and calls it (origin and path).
 */
export function checkServerUrl(v: unknown): string {
  if (
    typeof v !== 'string' ||
    !v.length ||
    v.length > MAX_SERVER_URL ||
    /\s/.test(v) ||
    CONTROL.test(v)
  )
    fail(`server: an http or https URL of at most ${MAX_SERVER_URL} characters, without spaces`);
  let u: URL | null = null;
  try {
    u = new URL(v);
  } catch {
    /* refused below */
  }
  if (!u || (u.protocol !== 'http:' && u.protocol !== 'https:') || !u.host)
    fail('server: an http or https URL (e.g. https://pacs.example/dicom-web)');
  if (u.username || u.password)
    fail(
      'server: a URL with a user name or password in it is refused: store credentials for the server instead',
    );
  if (v.includes('?') || v.includes('#'))
    fail('server: the DICOMweb base URL, without a query or fragment');
  return serverKey(u);
}

/** A UID (study or series). */
export function checkUid(v: unknown, what: string): string {
  if (typeof v !== 'string' || !UID.test(v))
    fail(`${what}: a DICOM UID (digits and dots, 1–64 characters)`);
  return v;
}

/** The series an import takes: 1–3 distinct UIDs. */
export function checkSeriesList(v: unknown): string[] {
  if (!Array.isArray(v) || Object.getPrototypeOf(v) !== Array.prototype)
    fail('series: a list of series UIDs');
  if (!v.length || v.length > MAX_IMPORT_SERIES)
    fail(`series: 1 to ${MAX_IMPORT_SERIES} series (an MR cine, an ultrasound, a SEG)`);
  const uids = (v as unknown[]).map((s) => checkUid(s, 'series'));
  if (new Set(uids).size !== uids.length) fail('series: each series once');
  return uids;
}

/** Text without control characters, at most `max` characters (`min` at least). */
function plainText(v: unknown, what: string, max: number, min = 0): string {
  if (typeof v !== 'string' || v.length < min || v.length > max || CONTROL.test(v))
    fail(`${what}: ${min ? `${min}–` : 'at most '}${max} characters, no control characters`);
  return v;
}

export const checkLabel = (v: unknown) => plainText(v, 'label', MAX_LABEL);

/** A study search: the known fields only, each short; a date (range) and a modality by pattern. */
export function checkStudyQuery(v: unknown): PacsStudyQuery {
  if (!isPlain(v)) return fail('query: an object of search fields');
  const q: PacsStudyQuery = {};
  for (const k of Object.keys(v))
    if (!(QUERY_TEXT as readonly string[]).includes(k) && k !== 'limit')
      fail(`query: unknown field (fields: ${QUERY_TEXT.join(', ')}, limit)`);
  for (const k of QUERY_TEXT)
    if (v[k] !== undefined) q[k] = plainText(v[k], `query ${k}`, MAX_QUERY_FIELD);
  if (q.studyDate && !/^(\d{8}|\d{8}-|-\d{8}|\d{8}-\d{8})$/.test(q.studyDate))
    fail('query studyDate: YYYYMMDD or a range YYYYMMDD-YYYYMMDD');
  if (q.modality && !/^[A-Za-z0-9_ ]{1,16}$/.test(q.modality))
    fail('query modality: a modality code (MR, US…)');
  if (v.limit !== undefined) {
    const n = v.limit;
    if (typeof n !== 'number' || !Number.isSafeInteger(n) || n < 1 || n > MAX_QUERY_LIMIT)
      fail(`query limit: a whole number from 1 to ${MAX_QUERY_LIMIT}`);
    q.limit = n;
  }
  return q;
}

/**
 * Credentials as the page hands them over once: `{ token }` (visible ASCII, the Authorization
 * header's), or `{ user, password }` (the user without ':', RFC 7617). Nothing else travels.
 */
export function checkCredentials(v: unknown): PacsCredentials {
  if (isPlain(v) && keysAre(v, ['token'])) {
    const t = v.token;
    if (typeof t !== 'string' || !/^[\x21-\x7e]+$/.test(t) || t.length > MAX_TOKEN)
      fail(`credentials: a token of 1–${MAX_TOKEN} visible ASCII characters`);
    return { token: t };
  }
  if (isPlain(v) && keysAre(v, ['user', 'password'])) {
    const user = plainText(v.user, 'credentials user', MAX_USER, 1);
    if (user.includes(':')) fail('credentials user: no ":" (HTTP basic)');
    return { user, password: plainText(v.password, 'credentials password', MAX_PASSWORD) };
  }
  return fail('credentials: { token } or { user, password }');
}

export function checkKeep(v: unknown): PacsKeep {
  if (v !== 'keychain' && v !== 'session') fail("keep: 'keychain' or 'session'");
  return v;
}

/** A Part 10 file begins with a 128-byte preamble, then 'DICM' (PS3.10 §7.1). */
const isPart10 = (b: Uint8Array) =>
  b.length >= 132 && b[128] === 0x44 && b[129] === 0x49 && b[130] === 0x43 && b[131] === 0x4d;

/**
 * The plan's files for STOW-RS: 1–3 `{ name, bytes, sopInstanceUid }`, each name once (sr.dcm,
 * seg.dcm, report.dcm), the bytes a Uint8Array of at most 64 MiB that is a Part 10 file, the
 * UID as the other channels take one, each once. Nothing else travels.
 */
export function checkPlanFiles(v: unknown): PacsPlanFile[] {
  if (!Array.isArray(v) || Object.getPrototypeOf(v) !== Array.prototype)
    fail('files: a list of the plan’s DICOM files');
  const list = v as unknown[];
  if (!list.length || list.length > PLAN_FILE_NAMES.length)
    fail(`files: 1 to ${PLAN_FILE_NAMES.length} files (${PLAN_FILE_NAMES.join(', ')})`);
  const files: PacsPlanFile[] = [];
  // By index, so a hole in a sparse list is refused rather than skipped.
  for (let i = 0; i < list.length; i++) {
    const f = list[i];
    if (!isPlain(f) || !keysAre(f, ['name', 'bytes', 'sopInstanceUid']))
      fail('files: each one { name, bytes, sopInstanceUid }');
    if (!(PLAN_FILE_NAMES as readonly unknown[]).includes(f.name))
      fail(`file name: ${PLAN_FILE_NAMES.join(', ')}`);
    const b = f.bytes;
    if (!(b instanceof Uint8Array) || Object.getPrototypeOf(b) !== Uint8Array.prototype)
      fail('file bytes: a Uint8Array');
    if (b.length > MAX_PLAN_FILE_BYTES)
      fail(`file bytes: at most ${MAX_PLAN_FILE_BYTES / 1024 / 1024} MiB`);
    if (!isPart10(b)) fail("file bytes: a DICOM Part 10 file ('DICM' after the 128-byte preamble)");
    const sopInstanceUid = checkUid(f.sopInstanceUid, 'file SOP instance');
    files.push({ name: f.name as PacsPlanFile['name'], bytes: b, sopInstanceUid });
  }
  if (new Set(files.map((f) => f.name)).size !== files.length) fail('files: each name once');
  if (new Set(files.map((f) => f.sopInstanceUid)).size !== files.length)
    fail('files: each SOP instance once');
  return files;
}
