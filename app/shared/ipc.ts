/**
 * The one IPC contract between the renderer and Electron main: `'domain:verb'` channels, the
 * argument checks main applies to every call (arguments come from a page, which is untrusted),
 * and the names the preload exposes (one function per channel, never raw ipcRenderer).
 * Pure: used by app/main (handlers), app/preload (the bridge) and tests.
 */
import { MAX_UPDATE_BYTES, ROOM_ID, ROOM_ID_RULE } from './schema/limits.ts';
import { MAX_STUDY_BYTES, STUDY_ID } from './study/identity.ts';
import { isPackageFile } from './study/schema.ts';
import { IpcArgumentError } from './ipcError.ts';
import {
  checkCredentials,
  checkKeep,
  checkLabel,
  checkPlanFiles,
  checkSeriesList,
  checkServerUrl,
  checkStudyQuery,
  checkUid,
  type ImportProgress,
  type PacsCredentials,
  type PacsExportSource,
  type PacsImportOutcome,
  type PacsKeep,
  type PacsPlanFile,
  type PacsSeries,
  type PacsServerEntry,
  type PacsStudy,
  type PacsStudyQuery,
} from './pacsContract.ts';

export { IpcArgumentError };

/** One file of a study kept in the library (the largest chunk a package may hold). */
export const MAX_LIBRARY_FILE_BYTES = 1024 * 1024 * 1024;

/** A study kept in the library (fetched from a session's peers). */
export interface KeptEntry {
  identity: { id: string; bytes: number };
  complete: boolean;
  keptAt: number;
}

export interface IpcContract {
  /** Append a Yjs update to the room's log; resolves with its sequence number once durable. */
  'store:append': { args: [room: string, update: Uint8Array]; result: number };
  /** The room's document as one update. */
  'store:load': { args: [room: string]; result: Uint8Array };
  /** Merge the room's log into one row. */
  'store:compact': { args: [room: string]; result: { rowsBefore: number; rowsAfter: number } };
  /** Comments of a room as CSV or JSON text (the page offers it as a download). */
  'comments:export': { args: [room: string, format: 'csv' | 'json']; result: string };
  /** Search the room's comments (author or text). */
  'comments:search': {
    args: [room: string, text: string];
    result: { id: string; author: string; text: string; time: number; phase: number }[];
  };
  /** Recently opened studies (display names only). */
  'study:recent': { args: []; result: string[] };
  /** Studies kept in the library folder (fetched from sessions' peers). */
  'library:list': { args: []; result: KeptEntry[] };
  /** Free bytes where the library lives. */
  'library:free': { args: []; result: number };
  /** One kept file of a study, or null. */
  'library:read': { args: [id: string, path: string]; result: Uint8Array | null };
  /** Keep one verified file of a study (written atomically). */
  'library:keep': { args: [id: string, path: string, bytes: Uint8Array]; result: true };
  /** Record a study in the library, complete or not yet. */
  'library:mark': { args: [id: string, bytes: number, complete: boolean]; result: true };
  /** Remove a kept study and its files. */
  'library:remove': { args: [id: string]; result: true };
  /**
   * Save the plan report: main asks where, writes the HTML and its PDF (Electron's printToPDF)
   * beside it; resolves with the HTML's path, or null if the user cancelled.
   */
  'report:save': { args: [html: string]; result: string | null };
  /** The servers main holds credentials for (never the secrets). */
  'pacs:servers': { args: []; result: PacsServerEntry[] };
  /**
   * Keep a server's credentials in main: in the OS keychain (refused where there is none) or for
   * this run only. They replace what was held for the server and never come back to the page.
   */
  'pacs:remember': {
    args: [server: string, credentials: PacsCredentials, keep: PacsKeep];
    result: PacsServerEntry;
  };
  /** Forget a server's credentials, wherever kept; false when none were held. */
  'pacs:forget': { args: [server: string]; result: boolean };
  /** QIDO-RS: the server's studies matching the query (its credentials looked up in main). */
  'pacs:search': { args: [server: string, query: PacsStudyQuery]; result: PacsStudy[] };
  /** QIDO-RS: a study's series, with their frames. */
  'pacs:series': { args: [server: string, study: string]; result: PacsSeries[] };
  /**
   * Import the chosen series of a study (WADO-RS, resumable) on the import thread: main asks where
   * to write the package (a new folder), then opens it as File ▸ Import does. Progress arrives
   * through `onImportProgress`; `importCancel` stops it.
   */
  'pacs:import': {
    args: [server: string, study: string, series: string[], label: string];
    result: PacsImportOutcome;
  };
  /**
   * Send Plan to PACS…: the source study's patient and study modules and the source series'
   * instances (QIDO-RS, WADO-RS metadata), which the page's export writes into the plan.
   */
  'pacs:source': {
    args: [server: string, study: string, series: string];
    result: PacsExportSource;
  };
  /** Send Plan to PACS…: STOW-RS of the plan's files into the study; true once all are stored. */
  'pacs:store': { args: [server: string, study: string, files: PacsPlanFile[]]; result: true };
  /** Cancel the running import (File ▸ Import's or the PACS's); false when none runs. */
  'import:cancel': { args: []; result: boolean };
}
/** The plan report's HTML, at most (the views are a few hundred KB each). */
export const MAX_REPORT_CHARS = 64 * 1024 * 1024;

/** Menu commands main hands to the page (the page does the work; no arguments travel). */
export const MENU_EVENTS = ['plan-report'] as const;
export type MenuEvent = (typeof MENU_EVENTS)[number];
/** The one main → page channel: a menu command, its name checked by the preload. */
export const MENU_CHANNEL = 'menu:event';
export type Channel = keyof IpcContract;

export const CHANNELS = [
  'store:append',
  'store:load',
  'store:compact',
  'comments:export',
  'comments:search',
  'study:recent',
  'library:list',
  'library:free',
  'library:read',
  'library:keep',
  'library:mark',
  'library:remove',
  'report:save',
  'pacs:servers',
  'pacs:remember',
  'pacs:forget',
  'pacs:search',
  'pacs:series',
  'pacs:import',
  'pacs:source',
  'pacs:store',
  'import:cancel',
] as const satisfies readonly Channel[];

/** The preload's function name for a channel: 'store:append' → 'storeAppend'. */
export type BridgeName<C extends string> = C extends `${infer D}:${infer V}`
  ? `${D}${Capitalize<V>}`
  : never;
export const bridgeName = <C extends Channel>(c: C) =>
  c.replace(/:(\w)/, (_, ch: string) => ch.toUpperCase()) as BridgeName<C>;

/**
 * What the preload exposes as `window.atriumHost`, derived from the contract (one function per
 * channel, named by bridgeName): the preload builds it and the page calls it by this one type.
 */
export type HostBridge = {
  readonly kind: 'electron';
  /** A menu command for the page (File › Plan Report…). */
  readonly onMenu: (fn: (command: MenuEvent) => void) => void;
  /** A running import's progress (File › Import's, or `pacsImport`'s). */
  readonly onImportProgress: (fn: (p: ImportProgress) => void) => void;
} & {
  readonly [C in Channel as BridgeName<C>]: (
    ...args: IpcContract[C]['args']
  ) => Promise<IpcContract[C]['result']>;
};
/** Compile-time: CHANNELS lists every channel of the contract. */
export const EVERY_CHANNEL_LISTED: Exclude<Channel, (typeof CHANNELS)[number]> extends never
  ? true
  : never = true;

const room = (v: unknown, what = 'room'): string => {
  if (typeof v !== 'string' || !ROOM_ID.test(v))
    throw new IpcArgumentError(`${what}: ${ROOM_ID_RULE}`);
  return v;
};
const bytes = (v: unknown): Uint8Array => {
  // Structured clone delivers a Uint8Array; anything else (arrays, objects with a length…) is
  // refused, as is one over the cap.
  if (!(v instanceof Uint8Array) || Object.getPrototypeOf(v) !== Uint8Array.prototype)
    throw new IpcArgumentError('update: bytes (Uint8Array) expected');
  if (v.length > MAX_UPDATE_BYTES)
    throw new IpcArgumentError(`update: ${v.length} bytes is over the ${MAX_UPDATE_BYTES}`);
  return v;
};
const text = (v: unknown, max: number, what: string): string => {
  if (typeof v !== 'string' || v.length > max)
    throw new IpcArgumentError(`${what}: a string of at most ${max} characters`);
  return v;
};

const studyId = (v: unknown): string => {
  if (typeof v !== 'string' || !STUDY_ID.test(v))
    throw new IpcArgumentError('study id: 64 lowercase hex digits (sha256 of the manifest)');
  return v;
};
const packageFile = (v: unknown): string => {
  if (typeof v !== 'string' || !isPackageFile(v))
    throw new IpcArgumentError('file: manifest.json or chunks/<name>.gz');
  return v;
};
const fileBytes = (v: unknown): Uint8Array => {
  if (!(v instanceof Uint8Array) || Object.getPrototypeOf(v) !== Uint8Array.prototype)
    throw new IpcArgumentError('file: bytes (Uint8Array) expected');
  if (v.length > MAX_LIBRARY_FILE_BYTES)
    throw new IpcArgumentError(`file: ${v.length} bytes is over the ${MAX_LIBRARY_FILE_BYTES}`);
  return v;
};

/** Check a call's arguments; returns them typed or throws IpcArgumentError. */
export function checkArgs<C extends Channel>(channel: C, args: unknown[]): IpcContract[C]['args'] {
  const n = {
    'store:append': 2,
    'store:load': 1,
    'store:compact': 1,
    'comments:export': 2,
    'comments:search': 2,
    'study:recent': 0,
    'library:list': 0,
    'library:free': 0,
    'library:read': 2,
    'library:keep': 3,
    'library:mark': 3,
    'library:remove': 1,
    'report:save': 1,
    'pacs:servers': 0,
    'pacs:remember': 3,
    'pacs:forget': 1,
    'pacs:search': 2,
    'pacs:series': 2,
    'pacs:import': 4,
    'pacs:source': 3,
    'pacs:store': 3,
    'import:cancel': 0,
  }[channel as Channel];
  if (n === undefined)
    throw new IpcArgumentError(`unknown channel ${String(channel).slice(0, 40)}`);
  if (args.length !== n) throw new IpcArgumentError(`${channel}: ${n} arguments expected`);
  switch (channel as Channel) {
    case 'store:append':
      return [room(args[0]), bytes(args[1])] as IpcContract[C]['args'];
    case 'store:load':
    case 'store:compact':
      return [room(args[0])] as IpcContract[C]['args'];
    case 'comments:export': {
      if (args[1] !== 'csv' && args[1] !== 'json')
        throw new IpcArgumentError("format: 'csv' or 'json'");
      return [room(args[0]), args[1]] as IpcContract[C]['args'];
    }
    case 'comments:search':
      return [room(args[0]), text(args[1], 200, 'search text')] as IpcContract[C]['args'];
    case 'study:recent':
    case 'library:list':
    case 'library:free':
    case 'pacs:servers':
    case 'import:cancel':
      return [] as IpcContract[C]['args'];
    case 'library:read':
      return [studyId(args[0]), packageFile(args[1])] as IpcContract[C]['args'];
    case 'library:keep':
      return [studyId(args[0]), packageFile(args[1]), fileBytes(args[2])] as IpcContract[C]['args'];
    case 'library:mark': {
      const n = args[1];
      if (typeof n !== 'number' || !Number.isSafeInteger(n) || n <= 0 || n > MAX_STUDY_BYTES)
        throw new IpcArgumentError('bytes: the study’s size, a positive integer');
      if (typeof args[2] !== 'boolean') throw new IpcArgumentError('complete: true or false');
      return [studyId(args[0]), n, args[2]] as IpcContract[C]['args'];
    }
    case 'library:remove':
      return [studyId(args[0])] as IpcContract[C]['args'];
    case 'report:save': {
      const html = text(args[0], MAX_REPORT_CHARS, 'report');
      if (!/^<!doctype html>/i.test(html))
        throw new IpcArgumentError('report: an HTML document (<!doctype html>…)');
      return [html] as IpcContract[C]['args'];
    }
    case 'pacs:remember':
      return [
        checkServerUrl(args[0]),
        checkCredentials(args[1]),
        checkKeep(args[2]),
      ] as IpcContract[C]['args'];
    case 'pacs:forget':
      return [checkServerUrl(args[0])] as IpcContract[C]['args'];
    case 'pacs:search':
      return [checkServerUrl(args[0]), checkStudyQuery(args[1])] as IpcContract[C]['args'];
    case 'pacs:series':
      return [checkServerUrl(args[0]), checkUid(args[1], 'study')] as IpcContract[C]['args'];
    case 'pacs:import':
      return [
        checkServerUrl(args[0]),
        checkUid(args[1], 'study'),
        checkSeriesList(args[2]),
        checkLabel(args[3]),
      ] as IpcContract[C]['args'];
    case 'pacs:source':
      return [
        checkServerUrl(args[0]),
        checkUid(args[1], 'study'),
        checkUid(args[2], 'series'),
      ] as IpcContract[C]['args'];
    case 'pacs:store':
      return [
        checkServerUrl(args[0]),
        checkUid(args[1], 'study'),
        checkPlanFiles(args[2]),
      ] as IpcContract[C]['args'];
  }
  throw new IpcArgumentError('unreachable');
}
