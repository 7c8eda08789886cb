/** npm 11 skips install scripts unless allowScripts approves them: prove the native build ran. */
import { describe, expect, it } from 'vitest';
import { createRequire } from 'node:module';
import { mkdtempSync, rmSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join } from 'node:path';

const require = createRequire(import.meta.url);

describe('native modules', () => {
  it('better-sqlite3 loads its compiled addon and opens a real WAL database file', () => {
    const Database = require('better-sqlite3') as typeof import('better-sqlite3');
    const dir = mkdtempSync(join(tmpdir(), 'atrium-sqlite-'));
    try {
      const db = new Database(join(dir, 'probe.db'));
      expect(db.pragma('journal_mode = WAL', { simple: true })).toBe('wal');
      db.exec('CREATE TABLE t (x INTEGER) STRICT');
      db.prepare('INSERT INTO t VALUES (?)').run(42);
      expect(db.prepare('SELECT x FROM t').get()).toEqual({ x: 42 });
      db.close();
    } finally {
      rmSync(dir, { recursive: true, force: true });
    }
  });
});
