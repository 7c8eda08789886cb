/**
 * What the application menu does, as plain functions over injected dialogs, so vitest runs them
 * against real files and a real store without the Electron binary; main.ts passes Electron's
 * dialog module. Paths come only from the dialogs or from main's own recent list, never from
 * the page. Every file written goes to a temp file first and is renamed into place.
 */
import { statSync } from 'node:fs';
import { writeFileAtomic } from './atomicFile.ts';
import { basename, resolve } from 'node:path';
import * as Y from 'yjs';
import { openStudy } from '../shared/study/reader.ts';
import { readScene } from '../shared/scene/sceneDoc.ts';
import { dirSource } from '../../preprocess/studyFs.ts';
import type { RecentStudies } from './recent.ts';
import type { Progress } from '../../preprocess/import/pipeline.ts';
import type { PacsImportOutcome } from '../shared/pacsContract.ts';
import { runImportInThread } from './importThread.ts';
import { ImportError } from '../../preprocess/import/volume.ts';
import type { Store } from './store.ts';

export interface Dialogs {
  /** A folder the user picked, or null if cancelled. */
  pickFolder(title: string): Promise<string | null>;
  /** A file path to save to, or null if cancelled. */
  savePath(title: string, defaultName: string, ext: string): Promise<string | null>;
  showError(title: string, message: string): void;
  /** What to import (MR, optional ultrasound and labels) and where to write it, or null. */
  pickImport?(): Promise<ImportChoice | null>;
  /** Where to write a study package (a new folder), or null if cancelled. */
  pickPackageFolder?(title: string, defaultName: string): Promise<string | null>;
  /**
   * The patient's heart rate (bpm), asked where the import's files carry none (`problem`: the
   * importer's words), or null if the user cancelled: never assumed.
   */
  askHeartRate?(problem: string): Promise<number | null>;
}

/** How an import ended (a failure throws): the same words the page gets for a PACS import. */
export type ImportOutcome = PacsImportOutcome;

export interface ImportChoice {
  mr: string[];
  us: string[];
  labels?: string;
  out: string;
  /** The user's heart rate, where the files carry none (asked after the importer says so). */
  heartRateBpm?: number;
}

export interface CommandDeps {
  store: Store;
  recent: RecentStudies;
  dialogs: Dialogs;
  /** Show this (validated) study package in the window. */
  showStudy(dir: string): void;
  /** The room the window works in (the one it loaded from the store), if any yet. */
  activeRoom(): string | null;
  /** Print a saved HTML file to PDF (Electron's printToPDF in an offscreen window). */
  printToPdf?(htmlPath: string): Promise<Uint8Array>;
  /** Told when an import starts and ends (the menu enables Cancel Import while one runs). */
  onImporting?(running: boolean): void;
}

export const SNAPSHOT_FORMAT = 'atrium-session-snapshot';

/** A session snapshot: the validated scene, the comments and the document itself (mergeable). */
export function sessionSnapshot(store: Store, room: string, studyLabel: string, now = Date.now()) {
  const update = store.load(room);
  const doc = new Y.Doc();
  Y.applyUpdate(doc, update);
  const { state, quarantined } = readScene(doc);
  return JSON.stringify(
    {
      format: SNAPSHOT_FORMAT,
      version: 1,
      createdAt: new Date(now).toISOString(),
      study: studyLabel,
      scene: { ...state, comments: undefined },
      comments: store.comments(room),
      quarantinedFields: quarantined,
      /** The Yjs document as one update, base64: merging it into a room restores the session. */
      yjsUpdate: Buffer.from(update).toString('base64'),
    },
    null,
    1,
  );
}

/** Check that a folder is a study package (manifest parsed and validated) before showing it. */
export async function checkStudyFolder(dir: string): Promise<string> {
  const abs = resolve(dir);
  if (!statSync(abs, { throwIfNoEntry: false })?.isDirectory())
    throw new Error(`${abs} is not a folder`);
  await openStudy(dirSource(abs)); // throws a StudyError naming the file and the problem
  return abs;
}

export function createCommands(deps: CommandDeps) {
  const { dialogs } = deps;
  let current: { dir: string; label: string } | null = null;
  let importing: AbortController | null = null;
  const fail = (title: string, e: unknown) => dialogs.showError(title, (e as Error).message);

  async function open(dir: string): Promise<boolean> {
    try {
      const abs = await checkStudyFolder(dir);
      current = { dir: abs, label: basename(abs) };
      deps.recent.add(abs, current.label);
      deps.showStudy(abs);
      return true;
    } catch (e) {
      fail('Cannot open the study', e);
      return false;
    }
  }
  /**
   * One import at a time: `choose` asks what and where (null: the user cancelled), `run` imports
   * into its `out` on the import thread, then the package opens. Nothing is left at `out` when
   * `run` fails (thrown) or is cancelled.
   */
  async function importWith<T extends { out: string }>(
    choose: () => Promise<T | null>,
    run: (choice: T, signal: AbortSignal) => Promise<unknown>,
  ): Promise<ImportOutcome> {
    if (importing) return 'busy';
    const choice = await choose();
    if (!choice) return 'no folder';
    if (importing) return 'busy'; // another began while the dialogs were open
    const ctl = (importing = new AbortController());
    deps.onImporting?.(true);
    try {
      await run(choice, ctl.signal);
    } catch (e) {
      if (ctl.signal.aborted) return 'cancelled';
      throw e;
    } finally {
      importing = null;
      deps.onImporting?.(false);
    }
    return (await open(choice.out)) ? 'opened' : 'not opened';
  }
  const room = () => {
    const r = deps.activeRoom();
    if (!r) dialogs.showError('Nothing to export', 'The window has not opened a session yet.');
    return r;
  };
  return {
    current: () => current,
    /** The study main.ts opened at start (command line or demo); not added to recent. */
    setInitial(dir: string) {
      current = { dir: resolve(dir), label: basename(dir) };
    },
    async openStudy(): Promise<boolean> {
      const dir = await dialogs.pickFolder('Open study package');
      return dir ? open(dir) : false;
    },
    async openRecent(path: string): Promise<boolean> {
      if (!deps.recent.list().some((r) => r.path === path)) return false;
      const ok = await open(path);
      if (!ok) deps.recent.remove(path); // gone or damaged: drop it from the menu
      return ok;
    },
    /**
     * File ▸ Import: the importer runs on a worker thread (main stays responsive), then the
     * package opens. A failure names the step and file; a cancel says nothing; either way nothing
     * is left at the output. One import at a time.
     */
    async importStudy(onProgress?: (p: Progress) => void): Promise<boolean> {
      try {
        const outcome = await importWith(
          async () => (await dialogs.pickImport?.()) ?? null,
          async (choice, signal) => {
            for (;;)
              try {
                return await runImportInThread(choice, onProgress, signal);
              } catch (e) {
                // Files without a heart rate: the user's is asked, then the import runs again.
                const bpm =
                  e instanceof ImportError && e.need === 'heartRate' && !signal.aborted
                    ? await dialogs.askHeartRate?.(e.problem)
                    : null;
                if (!bpm) throw e;
                choice = { ...choice, heartRateBpm: bpm };
              }
          },
        );
        return outcome === 'opened';
      } catch (e) {
        fail('Import failed', e);
        return false;
      }
    },
    /**
     * An import whose inputs main already has (Open from PACS): where to write the package is
     * asked (a new folder), `run` imports into it on the import thread, then it opens. One
     * import at a time with File ▸ Import's; File ▸ Cancel Import stops it too. A failure of
     * `run` is thrown, for the caller to put in its words.
     */
    importTo(
      title: string,
      defaultName: string,
      run: (out: string, signal: AbortSignal) => Promise<unknown>,
    ): Promise<ImportOutcome> {
      return importWith(
        async () => {
          const out = await dialogs.pickPackageFolder?.(title, defaultName);
          return out ? { out } : null;
        },
        (choice, signal) => run(choice.out, signal),
      );
    },
    /** File ▸ Cancel Import: stops the running import at once. */
    cancelImport(): boolean {
      if (!importing) return false;
      importing.abort();
      return true;
    },
    isImporting: () => importing !== null,
    async exportComments(format: 'csv' | 'json'): Promise<string | null> {
      const r = room();
      if (!r) return null;
      const path = await dialogs.savePath(
        `Export comments as ${format.toUpperCase()}`,
        `comments.${format}`,
        format,
      );
      if (!path) return null;
      try {
        writeFileAtomic(path, deps.store.exportComments(r, format));
        return path;
      } catch (e) {
        fail('Cannot export the comments', e);
        return null;
      }
    },
    /**
     * The plan report the page built: where to keep it, then the HTML and its PDF beside it
     * (printed by `printToPdf`, Electron's printToPDF in main.ts). Nothing is left half-written.
     */
    async saveReport(html: string): Promise<string | null> {
      const path = await dialogs.savePath('Save plan report', 'plan-report.html', 'html');
      if (!path) return null;
      try {
        writeFileAtomic(path, html);
        if (deps.printToPdf)
          writeFileAtomic(path.replace(/\.html?$/i, '') + '.pdf', await deps.printToPdf(path));
        return path;
      } catch (e) {
        fail('Cannot save the plan report', e);
        return null;
      }
    },
    async exportSnapshot(): Promise<string | null> {
      const r = room();
      if (!r) return null;
      const path = await dialogs.savePath('Export session snapshot', 'session.atrium.json', 'json');
      if (!path) return null;
      try {
        writeFileAtomic(path, sessionSnapshot(deps.store, r, current?.label ?? ''));
        return path;
      } catch (e) {
        fail('Cannot export the snapshot', e);
        return null;
      }
    },
  };
}
export type Commands = ReturnType<typeof createCommands>;
