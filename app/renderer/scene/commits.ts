/**
 * Commit throttling: a slider drag previews locally (a session overlay on the projection) and
 * commits to the document at a low rate — the first change at once, then at most one per
 * interval, the last one always — and on release, so a drag is a handful of document writes,
 * not one per input event. A click commits at once.
 */
export interface Committer {
  /** Commit `fn` now or, within `ms` of the last commit under `key`, once the interval ends. */
  soon(key: string, fn: () => void, ms?: number): void;
  /** Commit `fn` now, dropping what was pending under `key`. */
  now(key: string, fn: () => void): void;
  /** Write everything pending (before another writer touches the same fields). */
  flush(): void;
  /** Is a commit pending under `key` (a control mid-drag must not be reset under the user)? */
  pending(key: string): boolean;
  dispose(): void;
}

export function createCommitter(clock: () => number = () => performance.now()): Committer {
  const waiting = new Map<string, { fn: () => void; timer: ReturnType<typeof setTimeout> }>();
  const last = new Map<string, number>();
  const now = (key: string, fn: () => void) => {
    const c = waiting.get(key);
    if (c) clearTimeout(c.timer);
    waiting.delete(key);
    last.set(key, clock());
    fn();
  };
  return {
    soon(key, fn, ms = 250) {
      const c = waiting.get(key);
      if (c) return void (c.fn = fn);
      const wait = (last.get(key) ?? -Infinity) + ms - clock();
      if (wait <= 0) return now(key, fn);
      const timer = setTimeout(() => {
        const x = waiting.get(key);
        if (x) now(key, x.fn);
      }, wait);
      waiting.set(key, { fn, timer });
    },
    now,
    flush() {
      for (const [key, c] of [...waiting]) now(key, c.fn);
    },
    pending: (key) => waiting.has(key),
    dispose() {
      for (const c of waiting.values()) clearTimeout(c.timer);
      waiting.clear();
    },
  };
}
