/**
 * The desktop's PACS credentials on disk (app/main/pacsCredentials.ts, issue 32), with a real
 * file in a temporary userData. The keychain is a real cipher standing in for the OS keychain
 * (tests/support/testKeychain.ts: AES-256-GCM through node:crypto, its key held in this test
 * process only), because Electron's safeStorage cannot run here; the store under test is the
 * one main.ts gives Electron's real safeStorage.
 *
 * Asserted: the file never holds a secret — grepped for canaries (the password, the token, the
 * user name, their base64 and the basic header's value) — and is its owner's only; the
 * credentials come back after a restart, and not under another key; a keychain that cannot
 * encrypt (none, or Linux's fixed-key `basic_text`) is refused with a clear message and nothing
 * written, the session choice still working; a damaged file is a clear error, set aside whole
 * (never deleted) when credentials are entered again; a damaged entry is named by its server
 * and kept while the others change; a newer version's file is left alone; a write that fails
 * leaves the old file whole.
 */
import {
  existsSync,
  mkdirSync,
  mkdtempSync,
  readdirSync,
  readFileSync,
  rmSync,
  statSync,
  writeFileSync,
} from 'node:fs';
import { tmpdir } from 'node:os';
import { join } from 'node:path';
import { afterAll, describe, expect, it } from 'vitest';
import {
  CredentialsError,
  MAX_SERVERS,
  openPacsCredentials,
} from '../../app/main/pacsCredentials.ts';
import { testKeychain } from '../support/testKeychain.ts';

const root = mkdtempSync(join(tmpdir(), 'atrium-pacs-credentials-'));
afterAll(() => rmSync(root, { recursive: true, force: true }));
let n = 0;
/** A fresh userData folder and its credentials file's path. */
const userData = () => {
  const d = join(root, `user-${n++}`);
  mkdirSync(d);
  return { dir: d, file: join(d, 'pacs-credentials.json') };
};

const A = 'https://pacs-a.example/dicom-web';
const B = 'http://10.0.0.7:8042/dicom-web';
const PASSWORD = 'canary-pw-91c2e0';
const TOKEN = 'canary-token-5d1f77.eyJhbGciOi';
const USER = 'canary-user-ab12';
const b64 = (s: string) => Buffer.from(s).toString('base64');
/** Every form a secret could take in the file. */
const CANARIES = [PASSWORD, TOKEN, USER, b64(PASSWORD), b64(TOKEN), b64(`${USER}:${PASSWORD}`)];
const expectNoSecret = (text: string) => {
  for (const c of CANARIES) expect(text).not.toContain(c);
};
const errorOf = (f: () => unknown): Error => {
  try {
    f();
  } catch (e) {
    return e as Error;
  }
  throw new Error('it did not throw');
};

describe('PACS credentials in the keychain', () => {
  it('the file never holds a secret; the credentials come back after a restart, not under another key', () => {
    const { dir, file } = userData();
    const keychain = testKeychain();
    const s = openPacsCredentials(file, keychain);
    expect(s.lookup(A)).toBeNull();
    expect(s.remember(`${A}/`, { user: USER, password: PASSWORD }, 'keychain')).toEqual({
      server: A,
      kind: 'basic',
      kept: 'keychain',
    });
    s.remember(B, { token: TOKEN }, 'keychain');
    const text = readFileSync(file, 'utf8');
    expectNoSecret(text);
    expect(JSON.parse(text).servers[A]).toMatchObject({ kind: 'basic' });
    expect(statSync(file).mode & 0o777).toBe(0o600);
    expect(readdirSync(dir)).toEqual(['pacs-credentials.json']); // no temp file left
    expect(keychain.sealed).toBe(2);
    expectNoSecret(JSON.stringify(s.list()));
    expect(s.list()).toEqual([
      { server: B, kind: 'token', kept: 'keychain' },
      { server: A, kind: 'basic', kept: 'keychain' },
    ]);

    // A restart: the same file, the same keychain.
    const again = openPacsCredentials(file, keychain);
    expect(again.lookup(A)).toEqual({ user: USER, password: PASSWORD });
    expect(again.lookup('https://PACS-A.example/dicom-web/')).toEqual({
      user: USER,
      password: PASSWORD,
    });
    expect(again.lookup(B)).toEqual({ token: TOKEN });
    // Another machine's keychain (another key): refused by name, nothing of the secret said.
    const other = openPacsCredentials(file, testKeychain());
    const e = errorOf(() => other.lookup(A));
    expect(e).toBeInstanceOf(CredentialsError);
    expect(e.message).toMatch(
      new RegExp(
        `^the credentials stored for ${A} cannot be read .*forget them and enter them again`,
      ),
    );
    expectNoSecret(e.message);
    // Forget one: the other stays.
    expect(again.forget(A)).toBe(true);
    expect(again.forget(A)).toBe(false);
    expect(again.lookup(A)).toBeNull();
    expect(again.lookup(B)).toEqual({ token: TOKEN });
    expectNoSecret(readFileSync(file, 'utf8'));
  });

  it('no keychain: storing is refused, clearly, nothing written; the session choice works', () => {
    for (const keychain of [
      testKeychain({ available: false }),
      testKeychain({ backend: 'basic_text' }),
    ]) {
      const { file } = userData();
      const s = openPacsCredentials(file, keychain);
      const e = errorOf(() => s.remember(A, { user: USER, password: PASSWORD }, 'keychain'));
      expect(e).toBeInstanceOf(CredentialsError);
      expect(e.message).toMatch(
        keychain.available
          ? /no OS keychain was found .*fixed key.*not stored: keep them for this session only/
          : /OS keychain is not available .*not stored: keep them for this session only/,
      );
      expect(e.message).toContain(A);
      expectNoSecret(e.message);
      expect(existsSync(file)).toBe(false);
      expect(keychain.sealed).toBe(0);
      // For this run only: held in memory, never written.
      expect(s.remember(A, { user: USER, password: PASSWORD }, 'session').kept).toBe('session');
      expect(s.lookup(A)).toEqual({ user: USER, password: PASSWORD });
      expect(s.list()).toEqual([{ server: A, kind: 'basic', kept: 'session' }]);
      expect(existsSync(file)).toBe(false);
      expect(openPacsCredentials(file, keychain).lookup(A)).toBeNull(); // gone after a restart
    }
  });

  it('a session choice replaces what the keychain held for the server', () => {
    const { file } = userData();
    const s = openPacsCredentials(file, testKeychain());
    s.remember(A, { token: TOKEN }, 'keychain');
    s.remember(B, { token: TOKEN }, 'keychain');
    s.remember(A, { user: USER, password: PASSWORD }, 'session');
    expect(Object.keys(JSON.parse(readFileSync(file, 'utf8')).servers)).toEqual([B]);
    expect(s.lookup(A)).toEqual({ user: USER, password: PASSWORD });
    s.remember(A, { token: TOKEN }, 'keychain'); // and back: the session's is dropped
    expect(s.list().find((x) => x.server === A)).toEqual({
      server: A,
      kind: 'token',
      kept: 'keychain',
    });
  });

  it('a damaged file is a clear error, set aside whole when credentials are entered again', () => {
    for (const [damage, why] of [
      ['{"format": "atrium-pacs-credentials", "version": 1, "servers": {', /is not valid JSON/],
      ['[1, 2, 3]', /is not a atrium-pacs-credentials file/],
      ['{"format": "atrium-pacs-credentials", "version": 0, "servers": {}}', /is not version 1/],
      ['x'.repeat(1024 * 1024 + 1), /over 1048576/],
    ] as const) {
      const { dir, file } = userData();
      writeFileSync(file, damage);
      const s = openPacsCredentials(file, testKeychain());
      for (const read of [() => s.list(), () => s.lookup(A)]) {
        const e = errorOf(read);
        expect(e).toBeInstanceOf(CredentialsError);
        expect(e.message).toContain(file);
        expect(e.message).toMatch(why);
        expect(e.message).toMatch(/Entering credentials for a server again sets the file aside/);
        expect(e.message.length).toBeLessThan(400); // the file is not quoted
      }
      expect(readFileSync(file, 'utf8')).toBe(damage); // reading changes nothing
      s.remember(A, { token: TOKEN }, 'keychain');
      const aside = readdirSync(dir).filter((f) => f.startsWith('pacs-credentials.json.damaged-'));
      expect(aside).toHaveLength(1);
      expect(readFileSync(join(dir, aside[0]!), 'utf8')).toBe(damage); // nothing lost
      expect(s.lookup(A)).toEqual({ token: TOKEN });
      expect(s.list()).toEqual([{ server: A, kind: 'token', kept: 'keychain' }]);
    }
  });

  it('a damaged entry is named by its server and kept while the others change', () => {
    const { file } = userData();
    const keychain = testKeychain();
    const s = openPacsCredentials(file, keychain);
    s.remember(A, { user: USER, password: PASSWORD }, 'keychain');
    s.remember(B, { token: TOKEN }, 'keychain');
    const f = JSON.parse(readFileSync(file, 'utf8'));
    // B's sealed value altered (GCM refuses it), an entry of an unknown shape, a foreign key.
    const sealed: string = f.servers[B].sealed;
    f.servers[B].sealed = (sealed[0] === 'A' ? 'B' : 'A') + sealed.slice(1);
    f.servers['https://c.example/dicom-web'] = { kind: 'kerberos', ticket: 'opaque' };
    f.servers['not a url'] = { kind: 'token', sealed: 'AAAA', savedAt: 1 };
    writeFileSync(file, JSON.stringify(f));
    expect(s.lookup(A)).toEqual({ user: USER, password: PASSWORD });
    const e = errorOf(() => s.lookup(B));
    expect(e.message).toMatch(new RegExp(`^the credentials stored for ${B} cannot be read`));
    expect(errorOf(() => s.lookup('https://c.example/dicom-web')).message).toMatch(
      /cannot be read \(the entry is damaged\)/,
    );
    expect(s.list().map((x) => x.server)).toEqual([B, A]); // the unreadable shapes are not listed
    // Another server stored: the damaged entries are kept as they were.
    s.remember('https://d.example/dicom-web', { token: TOKEN }, 'keychain');
    const after = JSON.parse(readFileSync(file, 'utf8')).servers;
    expect(after[B].sealed).toBe(f.servers[B].sealed);
    expect(after['https://c.example/dicom-web']).toEqual({ kind: 'kerberos', ticket: 'opaque' });
    expect(after['not a url']).toEqual({ kind: 'token', sealed: 'AAAA', savedAt: 1 });
    // Forgetting the damaged one removes it; entering it again replaces it.
    expect(s.forget(B)).toBe(true);
    s.remember(B, { token: TOKEN }, 'keychain');
    expect(s.lookup(B)).toEqual({ token: TOKEN });
    expectNoSecret(readFileSync(file, 'utf8'));
  });

  it('a newer version’s file is left alone; a failed write keeps the old file whole; a cap on servers', () => {
    const { file } = userData();
    const newer = '{"format": "atrium-pacs-credentials", "version": 2, "servers": {}}';
    writeFileSync(file, newer);
    const s = openPacsCredentials(file, testKeychain());
    expect(errorOf(() => s.remember(A, { token: TOKEN }, 'keychain')).message).toMatch(
      /written by a newer Atrium \(version 2\).*Use that version of Atrium, or remove the file/,
    );
    expect(errorOf(() => s.forget(A)).message).toMatch(/newer Atrium/);
    expect(readFileSync(file, 'utf8')).toBe(newer);

    const u = userData();
    const t = openPacsCredentials(u.file, testKeychain());
    t.remember(A, { token: TOKEN }, 'keychain');
    const before = readFileSync(u.file, 'utf8');
    // The atomic write's temp file cannot be made (a folder is in its place): the write fails.
    mkdirSync(`${u.file}.${process.pid}.tmp`);
    expect(() => t.remember(B, { token: TOKEN }, 'keychain')).toThrow();
    expect(readFileSync(u.file, 'utf8')).toBe(before);
    expect(t.lookup(A)).toEqual({ token: TOKEN });
    rmSync(`${u.file}.${process.pid}.tmp`, { recursive: true });

    const c = userData();
    const full = openPacsCredentials(c.file, testKeychain());
    for (let i = 0; i < MAX_SERVERS; i++)
      full.remember(`https://pacs${i}.example/dicom-web`, { token: TOKEN }, 'keychain');
    expect(errorOf(() => full.remember(A, { token: TOKEN }, 'keychain')).message).toMatch(
      new RegExp(`credentials for ${MAX_SERVERS} servers are stored already: forget one first`),
    );
    full.remember('https://pacs0.example/dicom-web', { token: `${TOKEN}2` }, 'keychain'); // a replacement
    expect(full.lookup('https://pacs0.example/dicom-web')).toEqual({ token: `${TOKEN}2` });
  });

  it('a file that cannot be read is a clear error, and set aside, not deleted', () => {
    const { dir, file } = userData();
    mkdirSync(file); // something is there, and it is not a file
    const s = openPacsCredentials(file, testKeychain());
    expect(errorOf(() => s.lookup(A)).message).toMatch(
      new RegExp(`^the stored PACS credentials \\(${file}\\) cannot be read \\(EISDIR\\)`),
    );
    s.remember(A, { token: TOKEN }, 'keychain');
    expect(readdirSync(dir).sort()).toEqual([
      'pacs-credentials.json',
      expect.stringMatching(/^pacs-credentials\.json\.damaged-\d+$/),
    ]);
    expect(s.lookup(A)).toEqual({ token: TOKEN });
  });
});
