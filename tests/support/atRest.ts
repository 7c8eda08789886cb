/**
 * What lies at rest in a folder, for the tests of encryption at rest (issue 33): which files
 * hold a text in clear (UTF-8, as SQLite and Yjs write it, or UTF-16), and a digest of every
 * file, to show that a refused open left the folder as it was.
 */
import { createHash } from 'node:crypto';
import { readdirSync, readFileSync } from 'node:fs';
import { join } from 'node:path';

/** The files of `dir` (names, sorted) whose bytes hold any of `texts` in clear. */
export function filesHolding(dir: string, texts: readonly string[]): string[] {
  const forms = texts.flatMap((t) => [Buffer.from(t, 'utf8'), Buffer.from(t, 'utf16le')]);
  return readdirSync(dir)
    .sort()
    .filter((name) => {
      const bytes = readFileSync(join(dir, name));
      return forms.some((f) => bytes.includes(f));
    });
}

/** Each file of `dir` by name, with the SHA-256 of its bytes. */
export function folderDigest(dir: string): Record<string, string> {
  return Object.fromEntries(
    readdirSync(dir)
      .sort()
      .map((name) => [
        name,
        createHash('sha256')
          .update(readFileSync(join(dir, name)))
          .digest('hex'),
      ]),
  );
}
