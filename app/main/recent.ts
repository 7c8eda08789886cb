/**
 * Recent studies (session scope: local to this machine, never synced): a small JSON file in
 * userData, written atomically (atomicFile.ts). A damaged or foreign file is set aside
 * and the list starts empty; it never stops the app. Paths stay in main; the page sees labels.
 */
import { readFileSync, renameSync } from 'node:fs';
import { writeFileAtomic } from './atomicFile.ts';
import { isAbsolute } from 'node:path';

export interface RecentStudy {
  /** Absolute path of the package folder (main only). */
  path: string;
  /** Display label (the folder name); no patient data is read to make it. */
  label: string;
  openedAt: number;
}

export const MAX_RECENT = 10;
const MAX_FILE_BYTES = 64 * 1024;

function valid(e: unknown): e is RecentStudy {
  if (!e || typeof e !== 'object') return false;
  const r = e as Record<string, unknown>;
  return (
    typeof r.path === 'string' &&
    r.path.length > 0 &&
    r.path.length <= 4096 &&
    isAbsolute(r.path) &&
    !r.path.includes('\0') &&
    typeof r.label === 'string' &&
    r.label.length <= 200 &&
    typeof r.openedAt === 'number' &&
    Number.isFinite(r.openedAt)
  );
}

export interface RecentStudies {
  list(): readonly RecentStudy[];
  /** Put a study first (an existing entry moves up); keeps at most MAX_RECENT. */
  add(path: string, label: string, now?: number): void;
  remove(path: string): void;
  clear(): void;
  /** Why the file on disk was not used, if it was not. */
  readonly problem: string | null;
}

export function openRecentStudies(file: string): RecentStudies {
  let entries: RecentStudy[] = [];
  let problem: string | null = null;
  try {
    const text = readFileSync(file, 'utf8');
    if (text.length > MAX_FILE_BYTES) throw new Error(`${text.length} bytes is too large`);
    const json: unknown = JSON.parse(text);
    if (!Array.isArray(json)) throw new Error('not a list');
    entries = json.filter(valid).slice(0, MAX_RECENT);
    if (entries.length !== json.length) problem = `${json.length - entries.length} entries dropped`;
  } catch (e) {
    if ((e as NodeJS.ErrnoException).code !== 'ENOENT') {
      problem = `${file}: ${(e as Error).message}; starting an empty list`;
      try {
        renameSync(file, `${file}.damaged`);
      } catch {
        /* keep going with an empty list */
      }
    }
  }
  const save = () => writeFileAtomic(file, JSON.stringify(entries, null, 1));
  return {
    get problem() {
      return problem;
    },
    list: () => entries,
    add(path, label, now = Date.now()) {
      const e = { path, label: label.slice(0, 200), openedAt: now };
      if (!valid(e)) throw new Error('recent study: an absolute path is expected');
      entries = [e, ...entries.filter((x) => x.path !== path)].slice(0, MAX_RECENT);
      save();
    },
    remove(path) {
      entries = entries.filter((x) => x.path !== path);
      save();
    },
    clear() {
      entries = [];
      save();
    },
  };
}
