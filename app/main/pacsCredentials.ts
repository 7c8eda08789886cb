/**
 * DICOMweb credentials of the desktop app, per server (issue 32): a bearer token or a user and
 * password, kept either in the OS keychain — a file under userData whose every value is
 * encrypted by Electron's `safeStorage` (main.ts passes it; tests a real AES-256-GCM cipher) —
 * or in main's memory for this run only. Never in plain text: where the keychain cannot encrypt
 * (no secret service; Linux's `basic_text` fallback, a fixed key) storing is refused and says
 * why; the session choice still works. Never in a package, a shared document, a log, a URL or
 * a message: the file holds the server key, the kind and the sealed value; messages name the
 * server by its redacted URL and never a credential; the page gets the list without secrets.
 *
 * The file is written atomically (atomicFile.ts), readable by its owner only. An entry this
 * version cannot read (a sealed value the keychain will not open, a shape it does not know) is
 * kept as it is when others change, and a lookup of it says to forget it and enter it again. A
 * file that is not one at all is a clear error at every read, and is set aside (kept, as
 * `<file>.damaged-<time>`) only when the user stores or forgets credentials: nothing is lost.
 */
import { existsSync, readFileSync, renameSync } from 'node:fs';
import {
  checkCredentials,
  checkServerUrl,
  type PacsCredentials,
  type PacsKeep,
  type PacsServerEntry,
} from '../shared/pacsContract.ts';
import { writeFileAtomic } from './atomicFile.ts';

/** What main needs of a keychain: Electron's `safeStorage`, exactly as it is shaped. */
export interface Keychain {
  isEncryptionAvailable(): boolean;
  encryptString(plainText: string): Buffer;
  decryptString(encrypted: Buffer): string;
  /** Linux only (absent elsewhere): the secret store Electron found; 'basic_text' is none. */
  getSelectedStorageBackend?(): string;
}

/** Credentials could not be stored or read; the message names the server, never a secret. */
export class CredentialsError extends Error {
  override name = 'CredentialsError';
}

export const CREDENTIALS_FORMAT = 'atrium-pacs-credentials';
export const CREDENTIALS_VERSION = 1;
export const MAX_SERVERS = 100;
const MAX_FILE_BYTES = 1024 * 1024;
const MAX_SEALED_CHARS = 64 * 1024;

/** One server's entry as the file holds it. */
interface StoredEntry {
  kind: 'token' | 'basic';
  /** The credentials' JSON, encrypted by the keychain, base64. */
  sealed: string;
  savedAt: number;
}

export interface PacsCredentialStore {
  /** The servers held (the keychain's and this run's), without secrets. */
  list(): PacsServerEntry[];
  /** Keep `credentials` for the server, replacing what was held for it wherever it was. */
  remember(server: string, credentials: PacsCredentials, keep: PacsKeep): PacsServerEntry;
  /** Forget the server's credentials, wherever kept; false when none were held. */
  forget(server: string): boolean;
  /** The server's credentials, or null when none are held; CredentialsError when unreadable. */
  lookup(server: string): PacsCredentials | null;
}

const isEntry = (v: unknown): v is StoredEntry => {
  const e = v as Partial<StoredEntry> | null;
  return (
    !!e &&
    typeof e === 'object' &&
    (e.kind === 'token' || e.kind === 'basic') &&
    typeof e.sealed === 'string' &&
    e.sealed.length > 0 &&
    e.sealed.length <= MAX_SEALED_CHARS &&
    /^[A-Za-z0-9+/]+=*$/.test(e.sealed) &&
    typeof e.savedAt === 'number' &&
    Number.isFinite(e.savedAt)
  );
};
/** A key as remember writes it (a file edited by hand may hold others: listed never, kept). */
const isKey = (k: string) => {
  try {
    return checkServerUrl(k) === k;
  } catch {
    return false;
  }
};
const kindOf = (c: PacsCredentials) => ('token' in c ? 'token' : 'basic') as StoredEntry['kind'];

/** Why the keychain cannot keep a secret here, or null when it can. */
export function keychainProblem(k: Keychain): string | null {
  if (!k.isEncryptionAvailable())
    return 'the OS keychain is not available to this app (safeStorage cannot encrypt)';
  if (k.getSelectedStorageBackend?.() === 'basic_text')
    return 'no OS keychain was found (GNOME Keyring, KWallet): Electron would encrypt with a fixed key, which is plain text in effect';
  return null;
}

type FileState =
  { ok: true; entries: Map<string, unknown> } | { ok: false; problem: string; newer: boolean };

/** The credentials of `file` (e.g. `<userData>/pacs-credentials.json`), sealed by `keychain`. */
export function openPacsCredentials(
  file: string,
  keychain: Keychain,
  now: () => number = Date.now,
): PacsCredentialStore {
  const session = new Map<string, PacsCredentials>();

  function read(): FileState {
    let text: string;
    try {
      text = readFileSync(file, 'utf8');
    } catch (e) {
      if ((e as NodeJS.ErrnoException).code === 'ENOENT') return { ok: true, entries: new Map() };
      return {
        ok: false,
        problem: `cannot be read (${(e as NodeJS.ErrnoException).code ?? 'error'})`,
        newer: false,
      };
    }
    const bad = (problem: string, newer = false): FileState => ({ ok: false, problem, newer });
    if (text.length > MAX_FILE_BYTES) return bad(`is ${text.length} bytes, over ${MAX_FILE_BYTES}`);
    let json: unknown;
    try {
      json = JSON.parse(text);
    } catch {
      return bad('is not valid JSON'); // the parser's message would quote the file
    }
    const f = json as { format?: unknown; version?: unknown; servers?: unknown } | null;
    if (!f || typeof f !== 'object' || f.format !== CREDENTIALS_FORMAT)
      return bad(`is not a ${CREDENTIALS_FORMAT} file`);
    if (typeof f.version === 'number' && f.version > CREDENTIALS_VERSION)
      return bad(`was written by a newer Atrium (version ${f.version})`, true);
    if (f.version !== CREDENTIALS_VERSION || !f.servers || typeof f.servers !== 'object')
      return bad(`is not version ${CREDENTIALS_VERSION} of ${CREDENTIALS_FORMAT}`);
    // Own keys only, kept as they are (a key or entry this version does not read included).
    return { ok: true, entries: new Map(Object.entries(f.servers)) };
  }
  const damaged = (s: FileState & { ok: false }) =>
    new CredentialsError(
      `the stored PACS credentials (${file}) ${s.problem}: they cannot be used. ${
        s.newer
          ? 'Use that version of Atrium, or remove the file.'
          : 'Entering credentials for a server again sets the file aside (kept beside it) and starts a new one.'
      }`,
    );
  /** The file's entries for a change: a damaged file set aside (renamed, never deleted) first. */
  function forChange(): Map<string, unknown> {
    const s = read();
    if (s.ok) return s.entries;
    if (s.newer) throw damaged(s);
    if (existsSync(file)) renameSync(file, `${file}.damaged-${now()}`);
    return new Map();
  }
  function write(entries: Map<string, unknown>) {
    const servers = Object.fromEntries(entries);
    const text = JSON.stringify(
      { format: CREDENTIALS_FORMAT, version: CREDENTIALS_VERSION, servers },
      null,
      1,
    );
    writeFileAtomic(file, text, 0o600);
  }

  return {
    list() {
      const s = read();
      if (!s.ok) throw damaged(s);
      const out = new Map<string, PacsServerEntry>();
      for (const [server, e] of s.entries)
        if (isKey(server) && isEntry(e))
          out.set(server, { server, kind: e.kind, kept: 'keychain' });
      for (const [server, c] of session)
        out.set(server, { server, kind: kindOf(c), kept: 'session' });
      return [...out.values()].sort((a, b) => a.server.localeCompare(b.server));
    },

    remember(url, credentials, keep) {
      const server = checkServerUrl(url);
      const c = checkCredentials(credentials); // every path in checks it, not only IPC
      if (keep === 'session') {
        session.set(server, c);
        // What the keychain held for the server is stale now; a damaged file is left as it is
        // (this run's credentials are looked up first).
        const s = read();
        if (s.ok && s.entries.delete(server)) write(s.entries);
        return { server, kind: kindOf(c), kept: 'session' };
      }
      const problem = keychainProblem(keychain);
      if (problem)
        throw new CredentialsError(
          `${problem}, so the credentials for ${server} were not stored: keep them for this session only`,
        );
      const sealed = keychain.encryptString(JSON.stringify(c)).toString('base64');
      const entries = forChange();
      if (!entries.has(server) && entries.size >= MAX_SERVERS)
        throw new CredentialsError(
          `credentials for ${MAX_SERVERS} servers are stored already: forget one first`,
        );
      entries.set(server, { kind: kindOf(c), sealed, savedAt: now() } satisfies StoredEntry);
      write(entries);
      session.delete(server);
      return { server, kind: kindOf(c), kept: 'keychain' };
    },

    forget(url) {
      const server = checkServerUrl(url);
      const inSession = session.delete(server);
      const entries = forChange();
      if (!entries.delete(server)) return inSession;
      write(entries);
      return true;
    },

    lookup(url) {
      const server = checkServerUrl(url);
      const held = session.get(server);
      if (held) return held;
      const s = read();
      if (!s.ok) throw damaged(s);
      if (!s.entries.has(server)) return null;
      const e = s.entries.get(server);
      const unreadable = (why: string) =>
        new CredentialsError(
          `the credentials stored for ${server} cannot be read (${why}): forget them and enter them again`,
        );
      if (!isEntry(e)) throw unreadable('the entry is damaged');
      const problem = keychainProblem(keychain);
      if (problem) throw unreadable(problem);
      let plain: string;
      try {
        plain = keychain.decryptString(Buffer.from(e.sealed, 'base64'));
      } catch {
        throw unreadable('the keychain does not open them: they were stored under another key');
      }
      let c: PacsCredentials;
      try {
        c = checkCredentials(JSON.parse(plain));
      } catch {
        // Neither the parser's message nor the check's quotes a value: no secret in the message.
        throw unreadable('they are not credentials this app stored');
      }
      if (kindOf(c) !== e.kind) throw unreadable('the entry is damaged');
      return c;
    },
  };
}
