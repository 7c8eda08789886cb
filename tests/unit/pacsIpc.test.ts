/**
 * The PACS channels of the IPC contract (issue 32, the desktop's Open from PACS): every handler
 * refuses a foreign sender and malformed arguments — URLs that are not http(s), carry a user
 * and password, a query or a fragment, or are huge; UIDs that are not [0-9.]{1,64}; series
 * lists that are empty, long or repeat; search fields that are unknown, long or hold control
 * characters; credentials of another shape; wrong arity — before anything happens: the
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
import { isImportProgress } from '../../app/shared/pacsContract.ts';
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
    const bad: [PacsChannel, unknown[]][] = [
      ...urls.flatMap((u): [PacsChannel, unknown[]][] => [
        ['pacs:remember', [u, { token: 'abc' }, 'session']],
        ['pacs:forget', [u]],
        ['pacs:search', [u, q]],
        ['pacs:series', [u, study]],
        ['pacs:import', [u, study, ['1.2.3.1'], '']],
      ]),
      ...uids.flatMap((uid): [PacsChannel, unknown[]][] => [
        ['pacs:series', [URL_, uid]],
        ['pacs:import', [URL_, uid, ['1.2.3.1'], '']],
        ['pacs:import', [URL_, study, [uid], '']],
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
    ];
    for (const [c, args] of bad) {
      const what = `${c} ${JSON.stringify(args).slice(0, 80)}`;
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
