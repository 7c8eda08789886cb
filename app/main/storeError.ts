/**
 * The local store's one error type (store.ts, its cipher and its migration to encryption), and
 * how a SQLite failure reads to the user: what happened and what was, or was not, written.
 */

export class StoreError extends Error {
  override name = 'StoreError';
  constructor(
    message: string,
    /** 'key': the file does not open with the key it was given (a wrong key, or damaged). */
    readonly code: 'invalid' | 'full' | 'readonly' | 'io' | 'key',
  ) {
    super(message);
  }
}

/** A SQLite (or file system) failure as a StoreError; `path` names the file in the message. */
export function classify(e: unknown, path?: string): StoreError {
  if (e instanceof StoreError) return e;
  const err = e as { code?: string; message?: string };
  const code = err.code ?? '';
  if (code === 'SQLITE_FULL')
    return new StoreError('the disk is full: nothing was written', 'full');
  if (code === 'SQLITE_READONLY' || code.startsWith('SQLITE_READONLY'))
    return new StoreError('the store is read-only: nothing was written', 'readonly');
  // SQLCipher reads a wrong key and a damaged first page alike: the page does not authenticate.
  if (code === 'SQLITE_NOTADB')
    return new StoreError(
      `the store${path ? ` ${path}` : ''} does not open: it is encrypted under another key, or damaged, or not an Atrium store; it was left as it is`,
      'key',
    );
  return new StoreError(`store error: ${err.message ?? String(e)}`, 'io');
}
