/**
 * Studies from a folder the user picks or drops (browser build): the files become a StudySource
 * (the same reader checks them), and a folder that opens is kept in IndexedDB so the page can
 * reload onto it (`?study=local:`) and find it again after a restart. Nothing leaves the machine.
 */
import { TooLargeError, type StudySource } from '../../shared/study/io.ts';

export const LOCAL_STUDY = 'local:';
const DB = 'atrium-studies';
const STORE = 'picked';
/** A package holds a manifest and chunk files; a folder with far more is not one. */
const MAX_FILES = 10_000;

export interface PickedStudy {
  label: string;
  files: Map<string, Blob>;
}

export function filesSource(study: PickedStudy): StudySource {
  return {
    location: `folder ${study.label}`,
    async read(path, maxBytes) {
      const f = study.files.get(path);
      if (!f) throw new Error('not in the folder');
      if (f.size > maxBytes) throw new TooLargeError(`${f.size} bytes`);
      return new Uint8Array(await f.arrayBuffer());
    },
    list: async () => [...study.files.keys()],
  };
}

/** Files of an `<input webkitdirectory>`: paths relative to the picked folder. */
export function fromFileList(list: FileList): PickedStudy {
  const files = new Map<string, Blob>();
  let label = 'folder';
  if (list.length > MAX_FILES) throw new Error(`${list.length} files: not a study package`);
  for (const f of Array.from(list)) {
    const parts = (f.webkitRelativePath || f.name).split('/');
    if (parts.length > 1) label = parts[0]!;
    files.set(parts.slice(parts.length > 1 ? 1 : 0).join('/'), f);
  }
  return { label, files };
}

/** Files of a dropped folder (DataTransferItem → FileSystemDirectoryEntry, walked). */
export async function fromDrop(items: DataTransferItemList): Promise<PickedStudy> {
  const entry = Array.from(items)
    .map((i) => i.webkitGetAsEntry?.())
    .find((e) => e?.isDirectory);
  if (!entry) throw new Error('drop a study folder (the one holding manifest.json)');
  const files = new Map<string, Blob>();
  const walk = async (dir: FileSystemDirectoryEntry, prefix: string): Promise<void> => {
    const reader = dir.createReader();
    for (;;) {
      const batch = await new Promise<FileSystemEntry[]>((ok, fail) =>
        reader.readEntries(ok, fail),
      );
      if (!batch.length) return;
      for (const e of batch) {
        if (files.size > MAX_FILES) throw new Error(`over ${MAX_FILES} files: not a study package`);
        const rel = prefix + e.name;
        if (e.isDirectory) await walk(e as FileSystemDirectoryEntry, `${rel}/`);
        else
          files.set(
            rel,
            await new Promise<File>((ok, fail) => (e as FileSystemFileEntry).file(ok, fail)),
          );
      }
    }
  };
  await walk(entry as FileSystemDirectoryEntry, '');
  return { label: entry.name, files };
}

/** The database, with its store (made by a version upgrade if an earlier open left it out). */
function db(version?: number): Promise<IDBDatabase> {
  return new Promise((ok, fail) => {
    const req = indexedDB.open(DB, version);
    req.onupgradeneeded = () => {
      if (!req.result.objectStoreNames.contains(STORE)) req.result.createObjectStore(STORE);
    };
    req.onsuccess = () => {
      const d = req.result;
      if (d.objectStoreNames.contains(STORE)) return ok(d);
      d.close();
      db(d.version + 1).then(ok, fail);
    };
    req.onerror = () => fail(req.error);
  });
}
async function tx<T>(mode: IDBTransactionMode, fn: (s: IDBObjectStore) => IDBRequest<T>) {
  const d = await db();
  try {
    return await new Promise<T>((ok, fail) => {
      const t = d.transaction(STORE, mode);
      const req = fn(t.objectStore(STORE));
      t.oncomplete = () => ok(req.result);
      t.onerror = () => fail(t.error);
      t.onabort = () => fail(t.error ?? new Error('aborted'));
    });
  } finally {
    d.close();
  }
}

/** Keep the picked folder (its files are copied into IndexedDB, one transaction). */
export const savePicked = (s: PickedStudy) =>
  tx('readwrite', (st) => st.put({ label: s.label, files: [...s.files] }, 'current'));

export async function loadPicked(): Promise<PickedStudy | null> {
  const v = (await tx('readonly', (st) => st.get('current'))) as
    { label: string; files: [string, Blob][] } | undefined;
  return v ? { label: v.label, files: new Map(v.files) } : null;
}
