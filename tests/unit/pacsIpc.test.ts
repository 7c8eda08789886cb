/**
 * The PACS channels of the IPC contract (issue 32, the desktop's Open from PACS): every handler
 * refuses a foreign sender and malformed arguments — URLs that are not http(s), carry a user
 * and password, a query or a fragment, or are huge; UIDs that are not [0-9.]{1,64}; series
 * lists that are empty, long or repeat; search fields that are unknown, long or hold control
 * characters; credentials of another shape; the plan's files for STOW (`pacs:store`) that are
 * not 1–3 `{ name, bytes, sopInstanceUid }` with a known name each once, a plain Uint8Array of at
 * most 64 MiB that begins as a Part 10 file ('DICM' at 128) and a UID each once; wrong arity
 * — before anything happens: the
 * credentials file keeps its bytes, the keychain seals nothing, no dialog opens, nothing is
 * sent. No refusal repeats what it was given (a URL's password, a token). And the page's side
 * works: credentials kept in the keychain or for the session, listed without the secret,
 * forgotten. Real components: a credentials file on disk, sealed by a real AES-256-GCM cipher
 * standing in for the OS keychain (tests/support/testKeychain.ts), the real menu commands over a
 * real SQLite store.
 */
import { existsSync, mkdtempSync, readFileSync, rmSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join } from 'node:path';
import { afterAll, describe, expect, it } from 'vitest';
import { createCommands, type Dialogs } from '../../app/main/commands.ts';
import { createHandlers, type IpcCaller } from '../../app/main/ipc.ts';
import { openLibrary } from '../../app/main/library.ts';
import { createPacs } from '../../app/main/pacs.ts';
import { openPacsCredentials } from '../../app/main/pacsCredentials.ts';
import { openRecentStudies } from '../../app/main/recent.ts';
import { openStore } from '../../app/main/store.ts';
import { IpcArgumentError, type Channel } from '../../app/shared/ipc.ts';
import { checkArgs } from '../../app/shared/ipc.ts';
import { isImportProgress, MAX_PLAN_FILE_BYTES } from '../../app/shared/pacsContract.ts';
import { part10 } from '../support/part10.ts';
import { testKeychain } from '../support/testKeychain.ts';

const dir = mkdtempSync(join(tmpdir(), 'atrium-pacs-ipc-'));
const store = openStore(join(dir, 'store.sqlite'));
afterAll(() => {
  store.close();
  rmSync(dir, { recursive: true, force: true });
});
const file = join(dir, 'pacs-credentials.json');
const keychain = testKeychain();
const asked: string[] = [];
const dialogs: Dialogs = {
  pickFolder: async () => null,
  savePath: async () => null,
  showError: (t, m) => asked.push(`error ${t}: ${m}`),
  pickPackageFolder: async (title) => (asked.push(title), null),
};
const commands = createCommands({
  store,
  recent: openRecentStudies(join(dir, 'recent.json')),
  dialogs,
  showStudy: (d) => asked.push(`show ${d}`),
  activeRoom: () => null,
});
const handlers = createHandlers({
  store,
  library: openLibrary(join(dir, 'library')),
  recent: () => [],
  pacs: createPacs({ credentials: openPacsCredentials(file, keychain), imports: commands }),
});
const app: IpcCaller = { senderFrame: { url: 'atrium://app/index.html', parent: null } };
const URL_ = 'https://pacs.example:8443/dicom-web';
const CANARY = 'canary-Pa55w0rd-7f3e';

type PacsChannel = Extract<Channel, `pacs:${string}` | 'import:cancel'>;
const valid: Record<PacsChannel, unknown[]> = {
  'pacs:servers': [],
  'pacs:remember': [URL_, { user: 'dr-quill', password: CANARY }, 'keychain'],
  'pacs:forget': [URL_],
  'pacs:search': [URL_, { patientName: 'DOE^J*', studyDate: '20240101-', limit: 50 }],
  'pacs:series': [URL_, '1.2.826.0.1.3680043.9.7777.1'],
  'pacs:import': [URL_, '1.2.3', ['1.2.3.1', '1.2.3.2'], 'SA cine 2024-01-02'],
  'pacs:source': [URL_, '1.2.3', '1.2.3.1'],
  'pacs:store': [URL_, '1.2.3', [{ name: 'sr.dcm', bytes: part10(), sopInstanceUid: '2.25.7' }]],
  'import:cancel': [],
};
const fileBytes = () => (existsSync(file) ? readFileSync(file, 'latin1') : '(none)');

describe('the PACS channels', () => {
  it('keep credentials in the keychain or for the session, list them without the secret, forget them', async () => {
    const kept = await handlers['pacs:remember'](app, ...valid['pacs:remember']);
    expect(kept).toEqual({ server: URL_, kind: 'basic', kept: 'keychain' });
    // The URL as main keys it: origin and path, whatever the case of the host or a final slash.
    expect(
      await handlers['pacs:remember'](
        app,
        'http://PACS.example/other/',
        { token: CANARY },
        'session',
      ),
    ).toEqual({ server: 'http://pacs.example/other', kind: 'token', kept: 'session' });
    const listed = await handlers['pacs:servers'](app);
    expect(listed).toEqual([
      { server: 'http://pacs.example/other', kind: 'token', kept: 'session' },
      { server: URL_, kind: 'basic', kept: 'keychain' },
    ]);
    expect(JSON.stringify(listed)).not.toContain(CANARY);
    expect(fileBytes()).not.toContain(CANARY);
    expect(fileBytes()).not.toContain('dr-quill'); // the user name is sealed with the password
    expect(await handlers['pacs:forget'](app, 'http://pacs.example/other')).toBe(true);
    expect(await handlers['pacs:forget'](app, 'http://pacs.example/other')).toBe(false);
    expect((await handlers['pacs:servers'](app)).map((s) => s.server)).toEqual([URL_]);
    expect(await handlers['import:cancel'](app)).toBe(false); // none runs
  });

  it('take the plan as the export makes it: the server keyed, up to three files, the bytes as sent', () => {
    const files = (['sr.dcm', 'seg.dcm', 'report.dcm'] as const).map((name, i) => ({
      name,
      bytes: part10(300 + i),
      sopInstanceUid: `2.25.${i + 1}`,
    }));
    const [server, study, checked] = checkArgs('pacs:store', [`${URL_}/`, '1.2.3', files]);
    expect([server, study]).toEqual([URL_, '1.2.3']);
    expect(checked).toEqual(files);
    checked.forEach((f, i) => expect(f.bytes).toBe(files[i]!.bytes)); // not copied
    expect(checkArgs('pacs:source', ['http://PACS.example/dw/', '1.2', '1.2.3'])).toEqual([
      'http://pacs.example/dw',
      '1.2',
      '1.2.3',
    ]);
  });

  it('refuse every foreign sender on every PACS channel, with no side effect', async () => {
    const before = fileBytes();
    const sealed = keychain.sealed;
    const foreign: IpcCaller[] = [
      { senderFrame: null },
      { senderFrame: { url: 'https://evil.example/index.html', parent: null } },
      { senderFrame: { url: 'atrium://app.evil/index.html', parent: null } },
      { senderFrame: { url: 'atrium://app/index.html', parent: {} } },
      { senderFrame: { url: 'file:///index.html', parent: null } },
    ];
    for (const c of Object.keys(valid) as PacsChannel[])
      for (const f of foreign)
        await expect(
          handlers[c](f, ...valid[c]),
          `${c} from ${f.senderFrame?.url}`,
        ).rejects.toThrow(/refused/);
    expect(fileBytes()).toBe(before);
    expect(keychain.sealed).toBe(sealed);
    expect(asked).toEqual([]);
  });

  it('refuse malformed arguments on every PACS channel, repeating none of them', async () => {
    const before = fileBytes();
    const sealed = keychain.sealed;
    const hostile = JSON.parse('{"__proto__": {"polluted": true}, "patientName": "x"}') as unknown;
    const study = '1.2.3';
    const q = { patientName: 'DOE*' };
    const urls: unknown[] = [
      42,
      '',
      '/pacs', // relative: main has no page origin to resolve it against
      'ftp://pacs.example/dicom-web',
      'file:///etc/passwd',
      'javascript:alert(1)',
      'atrium://app/study',
      `http://atrium:${CANARY}@pacs.example/dicom-web`,
      `http://${CANARY}@pacs.example/dicom-web`,
      `https://pacs.example/dicom-web?token=${CANARY}`,
      `https://pacs.example/dicom-web#${CANARY}`,
      'https://pacs.example/dicom web',
      'https://pacs.example/dicom-web\n',
      `https://pacs.example/${'x'.repeat(2100)}`,
      { toString: () => URL_ },
    ];
    const uids: unknown[] = [
      '',
      '1.2.3a',
      '1'.repeat(65),
      '../1.2',
      '1.2 3',
      1.23,
      ['1.2'],
      '1.2\n',
    ];
    const sr = { name: 'sr.dcm', bytes: part10(), sopInstanceUid: '2.25.1' };
    const seg = { name: 'seg.dcm', bytes: part10(), sopInstanceUid: '2.25.2' };
    const store = (files: unknown): [PacsChannel, unknown[]] => [
      'pacs:store',
      [URL_, study, files],
    ];
    const notDicm = part10();
    notDicm[131] = 0x4e; // 'DICN'
    const atStart = new Uint8Array(256);
    atStart.set([0x44, 0x49, 0x43, 0x4d], 0);
    const bad: [PacsChannel, unknown[]][] = [
      ...urls.flatMap((u): [PacsChannel, unknown[]][] => [
        ['pacs:remember', [u, { token: 'abc' }, 'session']],
        ['pacs:forget', [u]],
        ['pacs:search', [u, q]],
        ['pacs:series', [u, study]],
        ['pacs:import', [u, study, ['1.2.3.1'], '']],
        ['pacs:source', [u, study, '1.2.3.1']],
        ['pacs:store', [u, study, [sr]]],
      ]),
      ...uids.flatMap((uid): [PacsChannel, unknown[]][] => [
        ['pacs:series', [URL_, uid]],
        ['pacs:import', [URL_, uid, ['1.2.3.1'], '']],
        ['pacs:import', [URL_, study, [uid], '']],
        ['pacs:source', [URL_, uid, '1.2.3.1']],
        ['pacs:source', [URL_, study, uid]],
        ['pacs:store', [URL_, uid, [sr]]],
        store([{ ...sr, sopInstanceUid: uid }]),
      ]),
      // The plan's files.
      store([]),
      store([sr, seg, { ...sr, name: 'report.dcm', sopInstanceUid: '2.25.3' }, sr]),
      store(sr),
      store('sr.dcm'),
      store({ 0: sr, length: 1 }),
      store(new Array(1)), // a hole
      store(Object.assign([sr, seg], { length: 3 })), // a hole after the files
      store([sr, { ...sr, sopInstanceUid: '2.25.9' }]), // a name twice
      store([sr, { ...seg, sopInstanceUid: sr.sopInstanceUid }]), // an instance twice
      store([{ ...sr, name: 'x.dcm' }]),
      store([{ ...sr, name: '../sr.dcm' }]),
      store([{ ...sr, name: 'SR.DCM' }]),
      store([{ ...sr, name: `${CANARY}.dcm` }]),
      store([{ ...sr, name: 'sr.dcm\u0000' }]),
      store([{ ...sr, extra: CANARY }]),
      store([{ name: sr.name, bytes: sr.bytes }]),
      store([{ ...sr, bytes: Array.from(sr.bytes) }]),
      store([{ ...sr, bytes: Buffer.from(sr.bytes) }]),
      store([{ ...sr, bytes: sr.bytes.buffer }]),
      store([{ ...sr, bytes: new Uint16Array(128) }]),
      store([{ ...sr, bytes: notDicm }]),
      store([{ ...sr, bytes: atStart }]),
      store([{ ...sr, bytes: part10(256).subarray(0, 131) }]),
      store([{ ...sr, bytes: part10(MAX_PLAN_FILE_BYTES + 1) }]),
      store([JSON.parse('{"__proto__": {"polluted": true}, "name": "sr.dcm"}')]),
      store([
        new (class {
          name = 'sr.dcm';
          bytes = part10();
          sopInstanceUid = '2.25.1';
        })(),
      ]),
      // The series list.
      ['pacs:import', [URL_, study, [], '']],
      ['pacs:import', [URL_, study, ['1.1', '1.2', '1.3', '1.4'], '']],
      ['pacs:import', [URL_, study, ['1.1', '1.1'], '']],
      ['pacs:import', [URL_, study, '1.1', '']],
      ['pacs:import', [URL_, study, { 0: '1.1', length: 1 }, '']],
      // The label.
      ['pacs:import', [URL_, study, ['1.1'], 'x'.repeat(129)]],
      ['pacs:import', [URL_, study, ['1.1'], 'a\u0000b']],
      ['pacs:import', [URL_, study, ['1.1'], 7]],
      // The query.
      ['pacs:search', [URL_, null]],
      ['pacs:search', [URL_, 'PatientName=DOE']],
      ['pacs:search', [URL_, [q]]],
      ['pacs:search', [URL_, hostile]],
      ['pacs:search', [URL_, { PatientName: 'DOE' }]],
      ['pacs:search', [URL_, { includefield: 'all' }]],
      ['pacs:search', [URL_, { patientName: 'x'.repeat(65) }]],
      ['pacs:search', [URL_, { patientId: 'a\rb' }]],
      ['pacs:search', [URL_, { description: 42 }]],
      ['pacs:search', [URL_, { studyDate: '2024-01-01' }]],
      ['pacs:search', [URL_, { studyDate: '20240101&limit=1' }]],
      ['pacs:search', [URL_, { modality: 'MR&x=1' }]],
      ['pacs:search', [URL_, { limit: 0 }]],
      ['pacs:search', [URL_, { limit: 1001 }]],
      ['pacs:search', [URL_, { limit: 2.5 }]],
      ['pacs:search', [URL_, { limit: '10' }]],
      // The credentials (never repeated in a refusal).
      ['pacs:remember', [URL_, {}, 'session']],
      ['pacs:remember', [URL_, `Bearer ${CANARY}`, 'session']],
      ['pacs:remember', [URL_, { token: '' }, 'session']],
      ['pacs:remember', [URL_, { token: `${CANARY} x` }, 'session']],
      ['pacs:remember', [URL_, { token: `${CANARY}\r\nX-Evil: 1` }, 'session']],
      ['pacs:remember', [URL_, { token: 'x'.repeat(8193) }, 'session']],
      ['pacs:remember', [URL_, { token: CANARY, user: 'u', password: 'p' }, 'session']],
      ['pacs:remember', [URL_, { user: `a:${CANARY}`, password: 'p' }, 'session']],
      ['pacs:remember', [URL_, { user: '', password: CANARY }, 'session']],
      ['pacs:remember', [URL_, { user: 'u', password: `${CANARY}\n` }, 'session']],
      ['pacs:remember', [URL_, { user: 'u', password: 'x'.repeat(1025) }, 'session']],
      ['pacs:remember', [URL_, { user: 'u' }, 'session']],
      ['pacs:remember', [URL_, { user: 'u', password: CANARY, extra: 1 }, 'session']],
      [
        'pacs:remember',
        [
          URL_,
          new (class {
            token = CANARY;
          })(),
          'session',
        ],
      ],
      ['pacs:remember', [URL_, { token: 'abc' }, 'disk']],
      ['pacs:remember', [URL_, { token: 'abc' }, true]],
      // Arity.
      ['pacs:servers', ['anything']],
      ['import:cancel', [1]],
      ['pacs:forget', []],
      ['pacs:search', [URL_]],
      ['pacs:series', [URL_, study, 'extra']],
      ['pacs:import', [URL_, study, ['1.1']]],
      ['pacs:remember', [URL_, { token: 'abc' }]],
      ['pacs:source', [URL_, study]],
      ['pacs:source', [URL_, study, '1.2.3.1', 'extra']],
      ['pacs:store', [URL_, study]],
      ['pacs:store', [URL_, study, [sr], 'extra']],
    ];
    for (const [c, args] of bad) {
      const short = (_: string, v: unknown) =>
        ArrayBuffer.isView(v) ? `(${v.byteLength} bytes)` : v; // not 64 MiB of digits
      const what = `${c} ${JSON.stringify(args, short).slice(0, 80)}`;
      const e = (await handlers[c](app, ...args).then(
        () => null,
        (x: unknown) => x,
      )) as Error | null;
      expect(e, what).toBeInstanceOf(IpcArgumentError);
      expect(e!.message, what).not.toContain(CANARY);
    }
    expect(fileBytes()).toBe(before);
    expect(keychain.sealed).toBe(sealed);
    expect(asked).toEqual([]);
    expect(({} as Record<string, unknown>).polluted).toBeUndefined();
  });

  it('progress reaches the page in one shape only', () => {
    expect(isImportProgress({ step: 'retrieve MR', fraction: 0.25 })).toBe(true);
    for (const p of [
      null,
      'retrieve',
      { step: 'x', fraction: 2 },
      { step: 'x', fraction: Number.NaN },
      { step: 1, fraction: 0 },
      { step: 'x'.repeat(201), fraction: 0 },
      { step: 'x', fraction: 0, html: '<img onerror=…>' },
    ])
      expect(isImportProgress(p), JSON.stringify(p)).toBe(false);
  });
});
