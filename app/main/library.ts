/**
 * The study library of the desktop app: studies fetched from a session's peers, kept under
 * `<userData>/library/<study id>/` as the package they are (manifest.json, chunks/…) with a
 * `kept.json` beside them ({ identity, complete, keptAt }). Every file is written atomically (a
 * reader sees it whole or not at all); names are checked by the IPC contract and again here.
 * The reader verifies every file against the manifest when the study is opened.
 */
import { mkdirSync, readFileSync, readdirSync, rmSync, statfsSync } from 'node:fs';
import { dirname, join, resolve, sep } from 'node:path';
import type { KeptEntry } from '../shared/ipc.ts';
import { STUDY_ID } from '../shared/study/identity.ts';
import { isPackageFile } from '../shared/study/schema.ts';
import { writeFileAtomic } from './atomicFile.ts';

export interface Library {
  list(): KeptEntry[];
  free(): number;
  read(id: string, path: string): Uint8Array | null;
  keep(id: string, path: string, bytes: Uint8Array): void;
  mark(id: string, bytes: number, complete: boolean): void;
  remove(id: string): void;
}

export function openLibrary(dir: string): Library {
  const root = resolve(dir);
  mkdirSync(root, { recursive: true });
  const fileOf = (id: string, path: string) => {
    if (!STUDY_ID.test(id) || !isPackageFile(path)) throw new Error('library: not a package file');
    const f = resolve(root, id, path);
    if (!f.startsWith(root + sep)) throw new Error('library: outside the library');
    return f;
  };
  const record = (id: string): KeptEntry | null => {
    try {
      const v = JSON.parse(readFileSync(join(root, id, 'kept.json'), 'utf8')) as KeptEntry;
      return v.identity?.id === id && typeof v.complete === 'boolean' ? v : null;
    } catch {
      return null;
    }
  };
  return {
    list: () =>
      readdirSync(root)
        .filter((id) => STUDY_ID.test(id))
        .map(record)
        .filter((r): r is KeptEntry => r !== null),
    free() {
      const s = statfsSync(root);
      return s.bavail * s.bsize;
    },
    read(id, path) {
      try {
        return new Uint8Array(readFileSync(fileOf(id, path)));
      } catch (e) {
        if ((e as NodeJS.ErrnoException).code === 'ENOENT') return null;
        throw e;
      }
    },
    keep(id, path, bytes) {
      const f = fileOf(id, path);
      mkdirSync(dirname(f), { recursive: true });
      writeFileAtomic(f, bytes);
    },
    mark(id, bytes, complete) {
      if (!STUDY_ID.test(id)) throw new Error('library: not a study id');
      mkdirSync(join(root, id), { recursive: true });
      const entry: KeptEntry = { identity: { id, bytes }, complete, keptAt: Date.now() };
      writeFileAtomic(join(root, id, 'kept.json'), JSON.stringify(entry));
    },
    remove(id) {
      if (!STUDY_ID.test(id)) throw new Error('library: not a study id');
      rmSync(join(root, id), { recursive: true, force: true });
    },
  };
}
