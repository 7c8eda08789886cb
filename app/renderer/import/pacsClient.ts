/**
 * The page's side of Open from PACS (browser build, issue 32): the DICOMweb client of the
 * importer's portable core (preprocess/import/dicomweb.ts), the credentials per server kept in
 * this tab's sessionStorage only, and a retrieve that resumes — the instances that arrived whole
 * are held in memory per series (dicomwebResume.ts), so Retrieve after a break or a Cancel asks
 * only for the rest. The retrieved Part 10 files become the importer's files as a picked DICOM
 * folder's would; the package's `source` block then comes from their tags (dicomSource.ts).
 *
 * The server must be this page's origin: the Content-Security-Policy allows `connect-src 'self'`
 * only, so a hospital's server is reached through the app's own origin (`npm start -- --pacs`,
 * scripts/pacsForward.ts, or a reverse proxy serving both).
 */
import {
  DicomWebError,
  redactUrl,
  searchSeries,
  searchStudies,
  type Credentials,
  type DicomWebServer,
  type SeriesHit,
  type StudyHit,
  type StudyQuery,
} from '../../../preprocess/import/dicomweb.ts';
import {
  memoryInstanceStore,
  retrieveMissing,
  type InstanceStore,
} from '../../../preprocess/import/dicomwebResume.ts';
import { preselectSeries, type SeriesRole } from '../../../preprocess/import/seriesChoice.ts';
import type { NamedFile } from './protocol.ts';

export { DicomWebError, preselectSeries, redactUrl };
export type { Credentials, DicomWebServer, SeriesHit, SeriesRole, StudyHit, StudyQuery };

/** The forward's path on this origin (scripts/pacsForward.ts). */
export const FORWARD_PATH = 'pacs';

/** Whether this page's server forwards /pacs/ to a PACS (`HEAD /pacs/` answers 204). */
export async function forwardPresent(): Promise<boolean> {
  try {
    const r = await fetch(new URL(`${FORWARD_PATH}/`, document.baseURI), { method: 'HEAD' });
    return r.status === 204;
  } catch {
    return false;
  }
}

export const forwardUrl = () => new URL(FORWARD_PATH, document.baseURI).href;

/**
 * The server's URL, absolute (a relative one is taken from the page), or why it cannot be
 * called from this page.
 */
export function serverUrl(typed: string): { url: string } | { problem: string } {
  let u: URL;
  try {
    u = new URL(typed.trim(), document.baseURI);
  } catch {
    return { problem: `“${redactUrl(typed)}” is not a URL` };
  }
  if (u.username || u.password)
    return { problem: 'a URL with a user name or password in it is refused: use Credentials' };
  if (u.origin !== location.origin)
    return {
      problem: `${redactUrl(u.href)} is another origin than this app's (${location.origin}): the page's Content-Security-Policy (connect-src 'self') does not let it call there. Start the app with npm start -- --pacs ${redactUrl(u.href)} and use ${forwardUrl()}, or serve the app and the PACS from one origin`,
    };
  return { url: u.href.replace(/\/+$/, '') };
}

// ---- credentials: this tab's session only ----

const KEY = 'atrium.pacs.credentials:';
const SERVER_KEY = 'atrium.pacs.server';

function session(): Storage | null {
  try {
    return window.sessionStorage;
  } catch {
    return null;
  }
}

const isCredentials = (v: unknown): v is Credentials =>
  !!v &&
  typeof v === 'object' &&
  (typeof (v as { token?: unknown }).token === 'string' ||
    (typeof (v as { user?: unknown }).user === 'string' &&
      typeof (v as { password?: unknown }).password === 'string'));

/** The credentials kept for `url` in this tab, if any (never localStorage, never the document). */
export function keptCredentials(url: string): Credentials | null {
  try {
    const v: unknown = JSON.parse(session()?.getItem(KEY + redactUrl(url)) ?? 'null');
    return isCredentials(v) ? v : null;
  } catch {
    return null;
  }
}

/** Keep (or, with null, forget) `url`'s credentials and remember it as the last server. */
export function keepCredentials(url: string, c: Credentials | null): void {
  const s = session();
  if (!s) return;
  s.setItem(SERVER_KEY, url);
  if (c) s.setItem(KEY + redactUrl(url), JSON.stringify(c));
  else s.removeItem(KEY + redactUrl(url));
}

export const lastServer = () => session()?.getItem(SERVER_KEY) ?? null;

/** A failure in the panels' words (the command line's credential flags named as the form's). */
export const pacsProblem = (e: unknown) =>
  e instanceof DicomWebError
    ? e.message.replace(/give --token, or --user and --password/, 'choose Credentials')
    : e instanceof Error
      ? e.message
      : String(e);

// ---- search and retrieve ----

export const server = (url: string, credentials: Credentials | null): DicomWebServer => ({
  url,
  ...(credentials ? { credentials } : {}),
});

export const findStudies = (s: DicomWebServer, q: StudyQuery) => searchStudies(s, q);
export const findSeries = (s: DicomWebServer, study: string) =>
  searchSeries(s, study, { frames: true });

/** Instances held per (server, series): what a second Retrieve need not ask for again. */
const held = new Map<string, InstanceStore & { instances: Map<string, Blob> }>();
const heldFor = (url: string, series: string) => {
  const k = `${redactUrl(url)} ${series}`;
  let s = held.get(k);
  if (!s) held.set(k, (s = memoryInstanceStore()));
  return s;
};

export interface PacsRetrieveProgress {
  role: SeriesRole;
  series: SeriesHit;
  held: number;
  of: number | null;
  bytes: number;
  /** The share of every chosen series' instances held, 0 to 1. */
  fraction: number;
}

/**
 * Retrieve the chosen series (what is already held is not asked for again) and hand back their
 * instances as the importer's files, by role. Throws DicomWebError with the instances that
 * arrived whole kept for the next call.
 */
export async function retrievePicked(
  s: DicomWebServer,
  study: string,
  picked: Partial<Record<SeriesRole, SeriesHit>>,
  onProgress: (p: PacsRetrieveProgress) => void,
): Promise<Partial<Record<SeriesRole, NamedFile[]>>> {
  const roles = (Object.entries(picked) as [SeriesRole, SeriesHit][]).filter(([, x]) => x);
  const total = roles.reduce((a, [, x]) => a + (x.instances ?? 1), 0) || 1;
  const out: Partial<Record<SeriesRole, NamedFile[]>> = {};
  let before = 0;
  for (const [role, series] of roles) {
    const store = heldFor(s.url, series.seriesInstanceUid);
    const share = series.instances ?? 1;
    const report = (p: { held: number; of: number | null; bytes: number }) =>
      onProgress({
        role,
        series,
        ...p,
        fraction: Math.min(1, (before + Math.min(p.held, p.of ?? share)) / total),
      });
    report({ held: store.size, of: series.instances, bytes: 0 });
    await retrieveMissing(s, study, series.seriesInstanceUid, store, {
      expected: series.instances,
      onProgress: report,
    });
    before += share;
    // Plain names, as a picked folder's files have: the DICOM reader's files sit in one folder.
    out[role] = [...store.instances.values()].map((b, i) => {
      const name = `${String(i + 1).padStart(5, '0')}.dcm`;
      return { name, file: new File([b], name, { type: 'application/dicom' }) };
    });
  }
  return out;
}

/** Forget what is held of `url`'s series once their import has its files. */
export function releaseHeld(url: string, series: readonly SeriesHit[]): void {
  for (const x of series) held.delete(`${redactUrl(url)} ${x.seriesInstanceUid}`);
}
