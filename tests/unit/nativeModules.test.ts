/** npm 11 skips install scripts unless allowScripts approves them: prove the native build ran. */
import { describe, expect, it } from 'vitest';
import { createRequire } from 'node:module';
import { mkdtempSync, readFileSync, rmSync } from 'node:fs';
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
  it("the store's binding, better-sqlite3-multiple-ciphers, built with SQLCipher's scheme", () => {
    const Database =
      require('better-sqlite3-multiple-ciphers') as typeof import('better-sqlite3-multiple-ciphers');
    const dir = mkdtempSync(join(tmpdir(), 'atrium-sqlcipher-'));
    try {
      const db = new Database(join(dir, 'probe.db'));
      db.pragma(`cipher = 'sqlcipher'`);
      expect(db.pragma('cipher', { simple: true })).toBe('sqlcipher');
      db.pragma(`key = "x'${'ab'.repeat(32)}'"`);
      expect(db.pragma('journal_mode = WAL', { simple: true })).toBe('wal');
      db.exec('CREATE TABLE t (x TEXT) STRICT');
      db.prepare('INSERT INTO t VALUES (?)').run('probe');
      db.close();
      // Encrypted: the header is SQLCipher's salt, not SQLite's magic string.
      expect(readFileSync(join(dir, 'probe.db')).subarray(0, 15).toString('latin1')).not.toBe(
        'SQLite format 3',
      );
    } finally {
      rmSync(dir, { recursive: true, force: true });
    }
  });
});
