/**
 * Where the command line's DICOMweb retrieve keeps whole instances, so a retrieve that broke (a
 * dropped connection, a server error, Ctrl+C) resumes where it stopped when the same command
 * runs again (issue 32). One folder per server, study and series, under the system's temporary
 * folder, named by a hash of the three (no UID, no server in the name), readable by its owner
 * only; each instance written beside its final name and renamed into place once whole, so a
 * file there is always a whole instance. The caller removes the folder once the package is
 * written (`remove`); it holds the patient's images until then, as a temporary folder did.
 *
 * The instances of this run are handed to the importer from memory (up to `MEMORY_BYTES` in
 * all; from disk past it, as earlier runs' are), each with its path for the readers that open
 * files, and its header parsed as it lands (dicomParse.ts keeps it): the import's listing then
 * finds the headers read while the network was the wait.
 */
import { createHash } from 'node:crypto';
import { mkdirSync, readdirSync, rmSync, statSync } from 'node:fs';
import { rename, writeFile } from 'node:fs/promises';
import { tmpdir } from 'node:os';
import { join } from 'node:path';
import { redactUrl } from './dicomweb.ts';
import type { InstanceStore } from './dicomwebResume.ts';
import { readDicomHeader } from './dicomParse.ts';
import type { ImportFile } from './io.ts';
import { nodeFile } from './nodeIo.ts';

/** Instances of this run held in memory for the import, in all (past it they are read from disk). */
const MEMORY_BYTES = 1 << 30;
const SUFFIX = '.dcm';
const PARTIAL = '.part';

/** A SOPInstanceUID is digits and dots (PS3.5 §9.1): as such it names its file. */
const fileName = (sop: string) =>
  /^[0-9.]{1,64}$/.test(sop)
    ? `${sop}${SUFFIX}`
    : `${createHash('sha256').update(sop).digest('hex').slice(0, 32)}${SUFFIX}`;

export interface DiskInstanceStore extends InstanceStore {
  /** The folder, for messages ("kept in …"). */
  readonly dir: string;
  /** How many instances the folder held before this run (what a resumed retrieve skipped). */
  readonly resumedFrom: number;
  /** Every instance put is on disk (or the write that failed, thrown). */
  settled(): Promise<void>;
  /** The importer's files: `sops` (the series as listed), or every instance held. */
  files(sops?: readonly string[] | null): Promise<ImportFile[]>;
  /** The folder and everything in it. */
  remove(): void;
}

/** The folder a retrieve of `series` from `serverUrl` keeps its instances in. */
export function instanceFolder(serverUrl: string, study: string, series: string, root = tmpdir()) {
  const key = createHash('sha256')
    .update(JSON.stringify([redactUrl(serverUrl).replace(/\/+$/, ''), study, series]))
    .digest('hex')
    .slice(0, 24);
  return join(root, `atrium-dicomweb-${key}`);
}

/** The store of `dir`: what an earlier run left there is held (half-written files dropped). */
export function diskInstanceStore(dir: string): DiskInstanceStore {
  mkdirSync(dir, { recursive: true, mode: 0o700 });
  const byName = new Set<string>(); // the instances held, by file name
  const fresh = new Map<string, ImportFile>(); // this run's, from memory
  const pending: Promise<Error | null>[] = [];
  const settled = async () => {
    const failed = (await Promise.all(pending.splice(0))).find((e) => e);
    if (failed) throw new Error(`an instance could not be kept in ${dir}: ${failed.message}`);
  };
  let inMemory = 0;
  for (const name of readdirSync(dir)) {
    if (name.endsWith(PARTIAL)) rmSync(join(dir, name), { force: true });
    else if (name.endsWith(SUFFIX) && statSync(join(dir, name)).isFile()) byName.add(name);
  }
  const resumedFrom = byName.size;
  return {
    dir,
    resumedFrom,
    has: (sop) => byName.has(fileName(sop)),
    get size() {
      return byName.size;
    },
    put(sop, blob) {
      // Written in the background: the next instance's bytes keep coming meanwhile. A write
      // that fails is held as its error (never an unhandled rejection) for `settled`.
      const name = fileName(sop);
      const path = join(dir, name);
      pending.push(
        (async () => {
          await writeFile(`${path}${PARTIAL}`, new Uint8Array(await blob.arrayBuffer()), {
            mode: 0o600,
          });
          await rename(`${path}${PARTIAL}`, path);
        })().then(
          () => null,
          (e: unknown) => (e instanceof Error ? e : new Error(String(e))),
        ),
      );
      byName.add(name);
      if (inMemory + blob.size > MEMORY_BYTES) return;
      inMemory += blob.size;
      const file: ImportFile = { name, path, blob };
      fresh.set(name, file);
      // Parsed now, while the next instance is on its way; a bad one is named by the import.
      void readDicomHeader(file).catch(() => {});
    },
    settled,
    async files(sops) {
      await settled();
      const names = sops ? sops.map(fileName).filter((n) => byName.has(n)) : [...byName];
      return Promise.all(names.sort().map((n) => fresh.get(n) ?? nodeFile(join(dir, n))));
    },
    remove: () => rmSync(dir, { recursive: true, force: true }),
  };
}
