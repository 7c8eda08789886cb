/** In-memory StudySource/StudySink for unit tests of the shared reader and writer. */
import { TooLargeError, type StudySink, type StudySource } from '../../app/shared/study/io.ts';

export function memoryStore(): {
  files: Map<string, Uint8Array>;
  sink: StudySink;
  source: StudySource;
} {
  const files = new Map<string, Uint8Array>();
  const pending = new Map<string, Uint8Array>();
  return {
    files,
    sink: {
      async write(path, bytes) {
        pending.set(path, bytes);
      },
      async commit() {
        files.clear();
        for (const [k, v] of pending) files.set(k, v);
      },
      async abort() {
        pending.clear();
      },
    },
    source: {
      location: 'memory',
      async read(path, maxBytes) {
        const f = files.get(path);
        if (!f) throw new Error('no such file');
        if (f.length > maxBytes) throw new TooLargeError(`${f.length} bytes`);
        return f;
      },
      async list() {
        return [...files.keys()];
      },
    },
  };
}
