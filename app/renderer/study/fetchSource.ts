/** StudySource over fetch: the browser build and the Electron window both read studies by URL. */
import { TooLargeError, type StudySource } from '../../shared/study/io.ts';

export function fetchSource(baseUrl: string): StudySource {
  const base = new URL(baseUrl.endsWith('/') ? baseUrl : `${baseUrl}/`, location.href);
  return {
    location: base.pathname,
    async read(path, maxBytes) {
      const res = await fetch(new URL(path, base), { cache: 'no-cache' });
      if (!res.ok) throw new Error(`HTTP ${res.status}`);
      const declared = Number(res.headers.get('content-length') ?? NaN);
      if (declared > maxBytes) throw new TooLargeError(`${declared} bytes`);
      if (!res.body) return new Uint8Array(await res.arrayBuffer());
      // Read with a running cap so a lying or missing Content-Length cannot exhaust memory.
      const reader = res.body.getReader();
      const parts: Uint8Array[] = [];
      let total = 0;
      for (;;) {
        const { value, done } = await reader.read();
        if (done) break;
        total += value.length;
        if (total > maxBytes) {
          void reader.cancel();
          throw new TooLargeError(`more than ${maxBytes} bytes`);
        }
        parts.push(value);
      }
      const out = new Uint8Array(total);
      let off = 0;
      for (const p of parts) {
        out.set(p, off);
        off += p.length;
      }
      return out;
    },
  };
}
