/** Node filesystem adapters for the shared study reader and writer. */
import { constants } from 'node:fs';
import { lstat, mkdir, open, readdir, realpath, rename, rm, writeFile } from 'node:fs/promises';
import { dirname, join, resolve, sep } from 'node:path';
import { randomBytes } from 'node:crypto';
import { TooLargeError, type StudySink, type StudySource } from '../app/shared/study/io.ts';

function inside(root: string, rel: string): string {
  const p = resolve(root, rel);
  if (p !== root && !p.startsWith(root + sep)) throw new Error(`path escapes the package: ${rel}`);
  return p;
}

/**
 * Open a file for reading only if it is a regular file inside `root`: not a symbolic link, not
 * a FIFO, device or socket (a FIFO would block the reader forever), not reached through a link
 * that leads out of the folder. Checked by lstat and a realpath prefix, then again on the open
 * descriptor (O_NOFOLLOW, O_NONBLOCK), so a swap between the check and the open is caught too.
 */
export async function openRegularInside(root: string, file: string) {
  const rootReal = await realpath(root);
  const st = await lstat(file);
  if (st.isSymbolicLink())
    throw new Error(`${file}: a symbolic link (only regular files are read)`);
  if (!st.isFile()) throw new Error(`${file}: not a regular file`);
  const real = await realpath(file);
  if (!real.startsWith(rootReal + sep)) throw new Error(`${file}: outside the package folder`);
  const fh = await open(real, constants.O_RDONLY | constants.O_NOFOLLOW | constants.O_NONBLOCK);
  const now = await fh.stat();
  if (!now.isFile() || now.ino !== st.ino || now.dev !== st.dev) {
    await fh.close();
    throw new Error(`${file}: changed while it was opened`);
  }
  return fh;
}

export function dirSource(dir: string): StudySource {
  const root = resolve(dir);
  return {
    location: root,
    async read(rel, maxBytes) {
      const fh = await openRegularInside(root, inside(root, rel));
      try {
        const { size } = await fh.stat();
        if (size > maxBytes) throw new TooLargeError(`${rel} is ${size} bytes`);
        const buf = new Uint8Array(size);
        let off = 0;
        while (off < size) {
          const { bytesRead } = await fh.read(buf, off, size - off, off);
          if (bytesRead === 0) break;
          off += bytesRead;
        }
        return off === size ? buf : buf.subarray(0, off);
      } finally {
        await fh.close();
      }
    },
    async list() {
      const out: string[] = [];
      const walk = async (rel: string): Promise<void> => {
        for (const d of await readdir(join(root, rel), { withFileTypes: true })) {
          const r = rel ? `${rel}/${d.name}` : d.name;
          if (d.isDirectory()) await walk(r);
          else if (d.isFile()) out.push(r); // links, FIFOs and devices are not package files
        }
      };
      await walk('');
      return out;
    },
  };
}

/** Writes into a sibling temp directory and renames it over `dir` on commit. */
export function dirSink(dir: string): StudySink {
  const target = resolve(dir);
  const tmp = `${target}.tmp-${randomBytes(6).toString('hex')}`;
  return {
    async write(rel, bytes) {
      const p = inside(tmp, rel);
      await mkdir(dirname(p), { recursive: true });
      await writeFile(p, bytes);
    },
    async commit() {
      await mkdir(dirname(target), { recursive: true });
      const old = `${target}.old-${randomBytes(6).toString('hex')}`;
      let moved = false;
      try {
        await rename(target, old);
        moved = true;
      } catch {
        /* no previous package */
      }
      await rename(tmp, target);
      if (moved) await rm(old, { recursive: true, force: true });
    },
    async abort() {
      await rm(tmp, { recursive: true, force: true });
    },
  };
}
