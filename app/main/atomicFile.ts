/** Files main writes in place (exports, the recent list): a reader sees the old file or the new one. */
import { closeSync, fsyncSync, openSync, renameSync, rmSync, writeSync } from 'node:fs';

/**
 * Write to a temp file beside `path`, fsync it, rename it over `path`. `mode`: the new file's
 * permissions (0o600 for one only its owner may read).
 */
export function writeFileAtomic(path: string, text: string | Uint8Array, mode = 0o666): void {
  const tmp = `${path}.${process.pid}.tmp`;
  try {
    const fd = openSync(tmp, 'w', mode);
    try {
      if (typeof text === 'string') writeSync(fd, text);
      else writeSync(fd, text);
      fsyncSync(fd);
    } finally {
      closeSync(fd);
    }
    renameSync(tmp, path);
  } catch (e) {
    rmSync(tmp, { force: true });
    throw e;
  }
}
