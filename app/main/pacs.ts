/**
 * Open from PACS in the desktop app, main's side (issue 32). The window's Content-Security-Policy
 * allows `connect-src 'self'` (atrium://app) only, so main speaks DICOMweb for the page, through
 * the importer's portable client (preprocess/import/dicomweb.ts): a study search and a study's
 * series (QIDO-RS, the series with their frames), and the import of the chosen series, which
 * runs on the import thread File ▸ Import uses (importThread.ts: main stays responsive, File ▸
 * Cancel Import or `import:cancel` stops it at once) over the command line's resumable retrieve
 * (nodeDicomweb.ts: the instances that arrived whole are kept, owner-only, so the same import
 * after a break or a Cancel asks only for the rest). The package goes where File ▸ Import's go:
 * a new folder the user picks in main's dialog, then it opens in the window and joins Open
 * Recent (commands.ts `importTo`).
 *
 * The page names a server by its URL (http or https, no user information: ipc's checks, and
 * again here); main looks its credentials up (pacsCredentials.ts) and never sends them back.
 * Every message names the server by its redacted URL (origin and path), carries no credential
 * (any that a server's answer echoes is cut out) and speaks the app's words, not the command
 * line's flags.
 *
 * Send Plan to PACS… (the page makes the plan's objects, as in the browser build): `source`
 * reads what the export writes into them — the source study's patient and study modules, the
 * source series' instances — and `store` sends the objects (one STOW-RS), both with the
 * credentials held here (preprocess/export/dicomwebOut.ts).
 */
import {
  searchSeries,
  searchStudies,
  type Credentials,
  type DicomWebServer,
} from '../../preprocess/import/dicomweb.ts';
import { readExportSource, storeInstances } from '../../preprocess/export/dicomwebOut.ts';
import type { Progress } from '../../preprocess/import/pipeline.ts';
import { chooseSeries } from '../../preprocess/import/seriesChoice.ts';
import {
  checkLabel,
  checkPlanFiles,
  checkSeriesList,
  checkServerUrl,
  checkStudyQuery,
  checkUid,
  type PacsCredentials,
  type PacsImportOutcome,
  type PacsExportSource,
  type PacsKeep,
  type PacsPlanFile,
  type PacsStudyQuery,
} from '../shared/pacsContract.ts';
import { runDicomWebImportInThread } from './importThread.ts';
import type { PacsCredentialStore } from './pacsCredentials.ts';

/** What the PACS import needs of the menu's commands (commands.ts): one import at a time. */
export interface PacsImports {
  importTo(
    title: string,
    defaultName: string,
    run: (out: string, signal: AbortSignal) => Promise<unknown>,
  ): Promise<PacsImportOutcome>;
  cancelImport(): boolean;
  isImporting(): boolean;
}

export interface PacsDeps {
  credentials: PacsCredentialStore;
  imports: PacsImports;
  /** A running import's progress (main.ts: the window's progress bar, title and page). */
  onProgress?: (p: Progress) => void;
  /** Where a retrieve keeps whole instances between tries (the system's temporary folder). */
  keepIn?: string;
  /** The longest wait for a server's answer, or its next bytes (ms; dicomweb's 60 s default). */
  timeoutMs?: number;
}

/** A PACS request failed: the message names the server (redacted) and the cause, no secret. */
export class PacsError extends Error {
  override name = 'PacsError';
}

/** What a message must never hold of `c`: the token, the password, the basic header's value. */
function secretsOf(c: Credentials | undefined): string[] {
  if (!c) return [];
  if ('token' in c) return [c.token];
  const basic = Buffer.from(`${c.user}:${c.password}`).toString('base64');
  // A password of a few characters would cut every such run out of a message: 4 at least.
  return [c.password, basic].filter((s) => s.length >= 4);
}

/**
 * A failure as the page (and Electron's log of a rejected handler) gets it: any credential cut
 * out, the command line's flags in the app's words.
 */
export function pacsMessage(e: unknown, c?: Credentials): string {
  let m = e instanceof Error ? e.message : String(e);
  for (const s of secretsOf(c)) m = m.split(s).join('[credentials]');
  return m
    .replace(/give --token, or --user and --password/g, 'store credentials for this server')
    .replace(/use --token or --user\/--password/g, 'store credentials for this server')
    .replace(/choose with --series <UID>\[,<UID>…\]/g, 'choose the series')
    .replace(/run the same command again/g, 'import the same series again');
}

/** The package folder's suggested name, from the label (never from the patient). */
export const folderName = (label: string) =>
  label
    .replace(/[^A-Za-z0-9 ._-]+/g, '-')
    .replace(/^[.\s-]+/, '')
    .trim()
    .slice(0, 60) || 'atrium-study';

export function createPacs(deps: PacsDeps) {
  /** The server as the client calls it, with the credentials main holds for it. */
  const serverOf = (url: string): DicomWebServer => {
    const key = checkServerUrl(url);
    const credentials = deps.credentials.lookup(key);
    return {
      url: key,
      ...(credentials ? { credentials } : {}),
      ...(deps.timeoutMs ? { timeoutMs: deps.timeoutMs } : {}),
    };
  };
  const guarded = async <T>(s: DicomWebServer, f: () => Promise<T>): Promise<T> => {
    try {
      return await f();
    } catch (e) {
      throw new PacsError(pacsMessage(e, s.credentials));
    }
  };
  return {
    servers: () => deps.credentials.list(),
    remember: (url: string, c: PacsCredentials, keep: PacsKeep) =>
      deps.credentials.remember(url, c, keep),
    forget: (url: string): boolean => deps.credentials.forget(url),

    async search(url: string, query: PacsStudyQuery) {
      const s = serverOf(url);
      const q = checkStudyQuery(query);
      return guarded(s, () => searchStudies(s, q));
    },

    async series(url: string, study: string) {
      const s = serverOf(url);
      const uid = checkUid(study, 'study');
      return guarded(s, () => searchSeries(s, uid, { frames: true }));
    },

    /**
     * The chosen series (their modalities say which is the MR cine, the ultrasound, the SEG)
     * into a package the user places, then opened. The choice is checked against the study
     * before the folder is asked for.
     */
    async import(
      url: string,
      study: string,
      series: string[],
      label: string,
    ): Promise<PacsImportOutcome> {
      const s = serverOf(url);
      const uid = checkUid(study, 'study');
      const picked = checkSeriesList(series);
      const name = checkLabel(label).trim();
      if (deps.imports.isImporting()) return 'busy'; // before anything is asked of the server
      await guarded(s, async () => chooseSeries(s.url, uid, await searchSeries(s, uid), picked));
      return guarded(s, () =>
        deps.imports.importTo(
          'Import from PACS: where to write the study package (a new folder)',
          folderName(name),
          (out, signal) =>
            runDicomWebImportInThread(
              {
                server: {
                  url: s.url,
                  ...(s.credentials ? { credentials: s.credentials } : {}),
                  ...(s.timeoutMs ? { timeoutMs: s.timeoutMs } : {}),
                },
                study: uid,
                series: picked,
                out,
                ...(name ? { label: name } : {}),
                ...(deps.keepIn ? { keepIn: deps.keepIn } : {}),
              },
              deps.onProgress,
              signal,
            ),
        ),
      );
    },

    /** The export's reading of the source study: its modules, the source series' instances. */
    async source(url: string, study: string, series: string): Promise<PacsExportSource> {
      const s = serverOf(url);
      const [st, se] = [checkUid(study, 'study'), checkUid(series, 'series')];
      return guarded(s, () => readExportSource(s, st, se));
    },

    /**
     * STOW-RS of the plan's objects into `study`: resolves once the server confirmed every one;
     * a failure names the server and the cause (the page then offers the files to download).
     */
    async store(url: string, study: string, files: PacsPlanFile[]): Promise<true> {
      const s = serverOf(url);
      const uid = checkUid(study, 'study');
      const checked = checkPlanFiles(files);
      await guarded(s, () => storeInstances(s, uid, checked));
      return true;
    },

    /** Stop the running import (File ▸ Import's or this one's). */
    cancel: (): boolean => deps.imports.cancelImport(),
  };
}
export type Pacs = ReturnType<typeof createPacs>;
