/**
 * The page's PACS behind one interface (issue 32), chosen once when the page starts: the browser
 * build's (pacsBrowser.ts: DICOMweb from the page to its own origin, credentials in this tab's
 * sessionStorage, the retrieve in the page and the import in its Web Worker) or the desktop's
 * (pacsDesktop.ts: the preload's functions — main speaks DICOMweb, keeps the credentials in the
 * OS keychain or for the session, imports on its thread and reopens the window). Open from PACS
 * (ui/pacsPanel.ts) and Send Plan to PACS… (boot/sendPlanAction.ts, import/pacsSend.ts) see only
 * this, so one panel and one button work in both.
 */
import type { PacsKeep, PacsPlanFile, PacsServerEntry } from '../../shared/pacsContract.ts';
import type { ExportSourceReader } from '../../../preprocess/export/exportPlan.ts';
import { desktopHost } from '../dom/desktopHost.ts';
import type { PickedStudy } from '../study/folderSource.ts';
import type { Credentials, SeriesHit, SeriesRole, StudyHit, StudyQuery } from './pacsClient.ts';
import { browserPacs } from './pacsBrowser.ts';
import { desktopPacs } from './pacsDesktop.ts';

/** The series the table chose, by role. */
export type PickedSeries = Partial<Record<SeriesRole, SeriesHit>>;

/** How a retrieve and its import ended: a status line, or a problem to show. */
export type OpenEnd = { say: string } | { refuse: string };

/** Where the form's credentials go, and what the form may show of them. */
export type CredentialsHome =
  | {
      /** Browser build: this tab's sessionStorage; the form is filled with them again. */
      where: 'tab';
      kept(url: string): Credentials | null;
    }
  | {
      /** Desktop: main (the OS keychain, or this session); they never come back to the page. */
      where: 'main';
      servers(): Promise<PacsServerEntry[]>;
      /** False when none were held. */
      forget(url: string): Promise<boolean>;
    };

/** Where Send Plan to PACS… sends: reads the source study, then stores the plan's objects. */
export interface PacsDestination extends ExportSourceReader {
  /** STOW-RS into `study`; rejects naming the server and the cause. */
  store(study: string, files: readonly PacsPlanFile[]): Promise<void>;
}

export interface PacsAccess {
  readonly credentials: CredentialsHome;
  /** The server field's hint. */
  readonly placeholder: string;
  /** The URL this host calls for what was typed, or why it cannot call it. */
  serverUrl(typed: string): { url: string } | { problem: string };
  /** The server the form starts with, if any. */
  defaultServer(): Promise<string | null>;
  /**
   * The form's credentials for `url`: the browser keeps them in this tab (null forgets them);
   * the desktop hands non-null ones to main, kept where `keep` says (null leaves main's).
   */
  useCredentials(url: string, c: Credentials | null, keep: PacsKeep): Promise<void>;
  search(url: string, q: StudyQuery): Promise<StudyHit[]>;
  /** The study's series, with their frames. */
  series(url: string, study: string): Promise<SeriesHit[]>;
  /**
   * Retrieve the chosen series and open them as the window's study (`label` names the package,
   * never the patient); `say` reports the progress. Never rejects: a failure is an end.
   */
  open(
    url: string,
    study: string,
    picked: PickedSeries,
    label: string,
    say: (text: string, fraction: number) => void,
  ): Promise<OpenEnd>;
  /** Stop the running retrieve or import. */
  cancel(): void;
  destination(url: string): PacsDestination;
}

/** The page's PACS: the desktop's where the preload's bridge is there, else the browser's. */
export function pacsAccess(o: { open: (p: PickedStudy) => Promise<boolean> }): PacsAccess {
  const host = desktopHost();
  return host ? desktopPacs(host) : browserPacs(o);
}
