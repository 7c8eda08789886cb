/**
 * The package a page kept in IndexedDB after an in-app import (folderSource's store, the one
 * `?study=local:` opens), read back as a StudySource: the e2e files' check of what was stored.
 */
import type { Page } from 'playwright-core';
import type { StudySource } from '../../app/shared/study/io.ts';

/** The package the page kept in IndexedDB (folderSource's store), as a StudySource. */
export async function storedPackage(
  page: Page,
): Promise<{ label: string; source: StudySource } | null> {
  const v = await page.evaluate(
    () =>
      new Promise<{ label: string; files: [string, string][] } | null>((ok, fail) => {
        const req = indexedDB.open('atrium-studies');
        // Never create the database here: that is the page's to do.
        req.onupgradeneeded = () => req.transaction!.abort();
        req.onerror = () => (req.error?.name === 'AbortError' ? ok(null) : fail(req.error));
        req.onsuccess = () => {
          const db = req.result;
          if (!db.objectStoreNames.contains('picked')) return ok(null);
          const get = db.transaction('picked').objectStore('picked').get('current');
          get.onsuccess = async () => {
            const r = get.result as { label: string; files: [string, Blob][] } | undefined;
            db.close();
            if (!r) return ok(null);
            const b64 = async (b: Blob) => {
              const u = new Uint8Array(await b.arrayBuffer());
              let s = '';
              for (let i = 0; i < u.length; i += 0x8000)
                s += String.fromCharCode(...u.subarray(i, i + 0x8000));
              return btoa(s);
            };
            ok({
              label: r.label,
              files: await Promise.all(
                r.files.map(async ([n, b]) => [n, await b64(b)] as [string, string]),
              ),
            });
          };
          get.onerror = () => fail(get.error);
        };
      }),
  );
  if (!v) return null;
  const files = new Map(v.files.map(([n, b]) => [n, new Uint8Array(Buffer.from(b, 'base64'))]));
  return {
    label: v.label,
    source: {
      location: 'indexeddb',
      async read(p) {
        const f = files.get(p);
        if (!f) throw new Error(`${p} not stored`);
        return f;
      },
      list: async () => [...files.keys()],
    },
  };
}
