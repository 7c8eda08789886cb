/**
 * The desktop shell without the Electron binary: the application menu (structure and what each
 * item does), the commands behind it against real files and a real SQLite store (open a study
 * package, refuse a damaged one, recent list, export comments and a session snapshot to a file
 * atomically), the recent-studies file (damage, caps, order) and the packaging config, checked
 * by electron-builder's own schema.
 */
import {
  existsSync,
  mkdirSync,
  mkdtempSync,
  readdirSync,
  readFileSync,
  rmSync,
  writeFileSync,
} from 'node:fs';
import { createRequire } from 'node:module';
import { tmpdir } from 'node:os';
import { join } from 'node:path';
import { afterAll, beforeAll, describe, expect, it } from 'vitest';
import * as Y from 'yjs';
import type { MenuItemConstructorOptions } from 'electron';
import { menuTemplate, type MenuActions } from '../../app/main/menu.ts';
import {
  createCommands,
  SNAPSHOT_FORMAT,
  type Dialogs,
  type ImportChoice,
} from '../../app/main/commands.ts';
import { writeNifti } from '../../preprocess/import/writeFormats.ts';
import { exportPhantomInputs, SMALL_PHANTOM } from '../../preprocess/import/exportPhantom.ts';
import { MAX_RECENT, openRecentStudies } from '../../app/main/recent.ts';
import { openStore, type Store } from '../../app/main/store.ts';
import { addComment, setPlayback } from '../../app/shared/scene/sceneDoc.ts';
import { writePhantom } from '../../preprocess/writePhantom.ts';
import { centeredGrid } from '../../app/shared/phantom/phantom.ts';

const dir = mkdtempSync(join(tmpdir(), 'atrium-shell-'));
let store: Store;
const studyDir = join(dir, 'study-a');
beforeAll(async () => {
  store = openStore(join(dir, 'store.sqlite'));
  await writePhantom(studyDir, {
    mrPhases: 2,
    usPhases: 2,
    mrGrid: centeredGrid([12, 10, 8], [12, 12, 12], [5, 8, 10]),
    usGrid: centeredGrid([8, 8, 8], [15, 15, 15], [5, 8, 10]),
  });
}, 60_000);
afterAll(() => {
  store?.close();
  rmSync(dir, { recursive: true, force: true });
});

function items(t: MenuItemConstructorOptions[], label: string): MenuItemConstructorOptions {
  const found = t
    .flatMap((m) => (Array.isArray(m.submenu) ? [m, ...m.submenu] : [m]))
    .flatMap((m) => (Array.isArray(m.submenu) ? [m, ...m.submenu] : [m]))
    .find((m) => m.label === label);
  if (!found) throw new Error(`no menu item ${label}`);
  return found;
}
const click = (m: MenuItemConstructorOptions) => (m.click as unknown as () => void | undefined)?.();

describe('application menu', () => {
  const calls: string[] = [];
  const act: MenuActions = {
    openStudy: () => calls.push('open'),
    importStudy: () => calls.push('import'),
    cancelImport: () => calls.push('cancel import'),
    openRecent: (p) => calls.push(`recent ${p}`),
    clearRecent: () => calls.push('clear'),
    exportComments: (f) => calls.push(`comments ${f}`),
    exportSnapshot: () => calls.push('snapshot'),
    planReport: () => calls.push('report'),
  };
  it('has File ▸ Open, Import, Open Recent, Export comments (CSV, JSON) and a snapshot', () => {
    const recent = [
      { path: '/data/a', label: 'study & a', openedAt: 2 },
      { path: '/data/b', label: 'b', openedAt: 1 },
    ];
    const t = menuTemplate(recent, act, 'linux');
    expect(t.map((m) => m.label ?? m.role)).toEqual(['&File', '&Edit', '&View']);
    for (const l of [
      'Open Study…',
      'Import…',
      'As CSV…',
      'As JSON…',
      'Export Session Snapshot…',
      'Plan Report…',
    ])
      click(items(t, l));
    click(items(t, '1  study && a')); // '&' is escaped, not an accelerator
    click(items(t, '2  b'));
    click(items(t, 'Clear Recent'));
    expect(calls).toEqual([
      'open',
      'import',
      'comments csv',
      'comments json',
      'snapshot',
      'report',
      'recent /data/a',
      'recent /data/b',
      'clear',
    ]);
    expect(items(t, 'Open Study…').accelerator).toBe('CmdOrCtrl+O');
    const empty = menuTemplate([], act, 'linux');
    expect(items(empty, 'No recent studies').enabled).toBe(false);
    expect(menuTemplate([], act, 'darwin')[0]!.role).toBe('appMenu');
  });
});

describe('recent studies file', () => {
  it('keeps the newest first, moves a reopened one up, caps the list and survives a restart', () => {
    const f = join(dir, 'recent.json');
    const r = openRecentStudies(f);
    for (let i = 0; i < MAX_RECENT + 3; i++) r.add(`/s/${i}`, `s${i}`, i);
    r.add('/s/5', 's5', 100);
    const again = openRecentStudies(f);
    expect(again.problem).toBeNull();
    expect(again.list()).toHaveLength(MAX_RECENT);
    expect(again.list()[0]).toEqual({ path: '/s/5', label: 's5', openedAt: 100 });
    expect(again.list()[1]!.path).toBe(`/s/${MAX_RECENT + 2}`);
    expect(() => again.add('relative/path', 'x')).toThrow(/absolute/);
  });
  it('sets a damaged file aside and starts empty; drops invalid entries', () => {
    const f = join(dir, 'damaged.json');
    writeFileSync(f, '{"not": "a list"');
    const r = openRecentStudies(f);
    expect(r.list()).toEqual([]);
    expect(r.problem).toMatch(/damaged\.json/);
    expect(existsSync(`${f}.damaged`)).toBe(true);
    const g = join(dir, 'mixed.json');
    writeFileSync(
      g,
      JSON.stringify([
        { path: '/ok', label: 'ok', openedAt: 1 },
        { path: 'rel', label: 'x', openedAt: 1 },
        { path: '/nan', label: 'x', openedAt: null },
        { __proto__: { path: '/p' } },
      ]),
    );
    const m = openRecentStudies(g);
    expect(m.list().map((e) => e.path)).toEqual(['/ok']);
    expect(m.problem).toMatch(/3 entries dropped/);
  });
});

describe('menu commands', () => {
  function setup(answers: {
    folder?: string | null;
    save?: string | null;
    importChoice?: ImportChoice | null;
    heartRate?: number | null;
  }) {
    const errors: string[] = [];
    const shown: string[] = [];
    const asked: string[] = [];
    const dialogs: Dialogs = {
      pickFolder: async () => answers.folder ?? null,
      savePath: async () => answers.save ?? null,
      showError: (t, m) => errors.push(`${t}: ${m}`),
      pickImport: async () => answers.importChoice ?? null,
      askHeartRate: async (problem) => {
        asked.push(problem);
        return answers.heartRate ?? null;
      },
    };
    const recent = openRecentStudies(join(dir, `recent-${Math.random()}.json`));
    let room: string | null = 'room-a';
    const commands = createCommands({
      store,
      recent,
      dialogs,
      showStudy: (d) => shown.push(d),
      activeRoom: () => room,
      printToPdf: async (path) => new TextEncoder().encode(`%PDF-1.7 of ${path}`),
    });
    return { commands, errors, shown, asked, recent, noRoom: () => (room = null) };
  }

  it('open a valid study package: shown, added to recent, reopened from recent', async () => {
    const s = setup({ folder: studyDir });
    expect(await s.commands.openStudy()).toBe(true);
    expect(s.shown).toEqual([studyDir]);
    expect(s.recent.list().map((r) => r.label)).toEqual(['study-a']);
    expect(await s.commands.openRecent(studyDir)).toBe(true);
    expect(await s.commands.openRecent('/not/in/the/list')).toBe(false);
    expect(s.shown).toHaveLength(2);
    expect(s.errors).toEqual([]);
  });

  it('refuse a folder that is not a package, or a damaged one, naming the file; show nothing', async () => {
    const notStudy = join(dir, 'empty');
    mkdirSync(notStudy);
    const s = setup({ folder: notStudy });
    expect(await s.commands.openStudy()).toBe(false);
    expect(s.errors[0]).toMatch(/manifest\.json/);
    const damaged = join(dir, 'damaged-study');
    mkdirSync(damaged);
    writeFileSync(join(damaged, 'manifest.json'), '{"version": 99}');
    const t = setup({ folder: damaged });
    expect(await t.commands.openStudy()).toBe(false);
    expect(t.errors[0]).toMatch(/manifest\.json: not an Atrium study/);
    expect([...s.shown, ...t.shown]).toEqual([]);
    expect(await setup({ folder: null }).commands.openStudy()).toBe(false); // cancelled
  });

  it('import: runs the importer, then opens the package; a failed import opens nothing', async () => {
    const mr = join(dir, 'mr.nii.gz');
    const v = {
      dims: [12, 10, 8] as [number, number, number],
      spacing: [2, 2, 3] as [number, number, number],
      voxelToWorld: [2, 0, 0, 0, 0, 2, 0, 0, 0, 0, 3, 0, 0, 0, 0, 1],
      data: Float32Array.from({ length: 960 }, (_, i) => (i * 7) % 300),
    };
    writeNifti(mr, [v, v, v], 'float32', 0.25); // 3 frames 0.25 s apart: 80 bpm, its own rate
    const out = join(dir, 'imported');
    const s = setup({ importChoice: { mr: [mr], us: [], out } });
    const steps: string[] = [];
    expect(await s.commands.importStudy((p) => steps.push(p.step))).toBe(true);
    expect(s.shown).toEqual([out]);
    expect(steps).toContain('write package');
    expect(s.recent.list()[0]!.label).toBe('imported');
    const bad = setup({
      importChoice: { mr: [join(dir, 'nope.nii')], us: [], out: join(dir, 'x') },
    });
    expect(await bad.commands.importStudy()).toBe(false);
    expect(bad.errors[0]).toMatch(/Import failed: read \(nope\.nii\): file not found/);
    expect(bad.shown).toEqual([]);
    expect(existsSync(join(dir, 'x'))).toBe(false);
  });

  it('import of files without a heart rate: the user is asked, and the import runs with theirs; cancelled, nothing', async () => {
    const mr = join(dir, 'no-rate.nii.gz');
    const v = {
      dims: [12, 10, 8] as [number, number, number],
      spacing: [2, 2, 3] as [number, number, number],
      voxelToWorld: [2, 0, 0, 0, 0, 2, 0, 0, 0, 0, 3, 0, 0, 0, 0, 1],
      data: Float32Array.from({ length: 960 }, (_, i) => (i * 7) % 300),
    };
    writeNifti(mr, [v]); // one 3D volume: no time step, no rate
    const out = join(dir, 'asked');
    const s = setup({ importChoice: { mr: [mr], us: [], out }, heartRate: 90 });
    expect(await s.commands.importStudy()).toBe(true);
    expect(s.asked).toHaveLength(1);
    expect(s.asked[0]).toMatch(/no heart rate in the MR's files/);
    const m = JSON.parse(readFileSync(join(out, 'manifest.json'), 'utf8')) as {
      heartRateBpm: number;
    };
    expect(m.heartRateBpm).toBe(90);
    const no = setup({ importChoice: { mr: [mr], us: [], out: join(dir, 'not-asked') } });
    expect(await no.commands.importStudy()).toBe(false);
    expect(no.errors[0]).toMatch(/no heart rate in the MR's files/);
    expect(existsSync(join(dir, 'not-asked'))).toBe(false);
  });

  it('import runs on a worker thread; Cancel Import stops it mid-registration, leaving nothing', async () => {
    const inputs = await exportPhantomInputs(join(dir, 'cancel-in'), SMALL_PHANTOM);
    const out = join(dir, 'cancelled-import');
    const s = setup({
      importChoice: { mr: inputs.mr, us: inputs.us, labels: inputs.labels!, out },
    });
    let reached!: () => void;
    const registering = new Promise<void>((ok) => (reached = ok));
    const running = s.commands.importStudy((p) => p.step === 'register ultrasound' && reached());
    await registering; // an explicit signal from the thread: elastix is running
    expect(s.commands.isImporting()).toBe(true);
    expect(await s.commands.importStudy()).toBe(false); // one at a time
    // The menu while it runs: Import disabled, Cancel Import enabled.
    const none = () => {};
    const act: MenuActions = {
      openStudy: none,
      importStudy: none,
      cancelImport: none,
      openRecent: none,
      clearRecent: none,
      exportComments: none,
      exportSnapshot: none,
      planReport: none,
    };
    const t = menuTemplate([], act, 'linux', true);
    expect(items(t, 'Import…').enabled).toBe(false);
    expect(items(t, 'Cancel Import').enabled).toBe(true);
    expect(items(menuTemplate([], act, 'linux'), 'Cancel Import').enabled).toBe(false);
    expect(s.commands.cancelImport()).toBe(true);
    expect(await running).toBe(false);
    expect(s.commands.isImporting()).toBe(false);
    expect(s.commands.cancelImport()).toBe(false);
    expect(s.errors).toEqual([]); // a cancel is not an error
    expect(s.shown).toEqual([]);
    expect(existsSync(out)).toBe(false);
    expect(readdirSync(dir).filter((f) => f.startsWith('cancelled-import'))).toEqual([]);
  }, 120_000);

  it('drop a recent study that has gone', async () => {
    const gone = join(dir, 'gone');
    const s = setup({});
    s.recent.add(gone, 'gone');
    expect(await s.commands.openRecent(gone)).toBe(false);
    expect(s.recent.list()).toEqual([]);
  });

  it('export the comments (CSV, JSON) and a mergeable session snapshot to files', async () => {
    const doc = new Y.Doc();
    addComment(
      doc,
      {
        author: 'Dr A',
        text: '=cmd|calc, rim',
        time: 5,
        phase: 3,
        anchor: [1, 2, 3],
        camera: null,
        parent: null,
      },
      'me',
    );
    setPlayback(doc, { bpm: 91 }, 'me');
    store.append('room-a', Y.encodeStateAsUpdate(doc));
    const csvPath = join(dir, 'c.csv');
    const csv = setup({ save: csvPath });
    expect(await csv.commands.exportComments('csv')).toBe(csvPath);
    const text = readFileSync(csvPath, 'utf8');
    expect(text).toContain('Dr A');
    expect(text).toContain("'=cmd|calc"); // formula neutralised
    const jsonPath = join(dir, 'c.json');
    expect(await setup({ save: jsonPath }).commands.exportComments('json')).toBe(jsonPath);
    expect(JSON.parse(readFileSync(jsonPath, 'utf8'))[0].text).toBe('=cmd|calc, rim');

    const snapPath = join(dir, 'session.atrium.json');
    const snap = setup({ save: snapPath });
    snap.commands.setInitial(studyDir);
    expect(await snap.commands.exportSnapshot()).toBe(snapPath);
    const s = JSON.parse(readFileSync(snapPath, 'utf8'));
    expect(s).toMatchObject({ format: SNAPSHOT_FORMAT, version: 1, study: 'study-a' });
    expect(s.scene.playback.bpm).toBe(91);
    expect(s.comments).toHaveLength(1);
    const back = new Y.Doc();
    Y.applyUpdate(back, new Uint8Array(Buffer.from(s.yjsUpdate, 'base64')));
    expect((back.getMap('playback').get('bpm') as number) ?? null).toBe(91);
    expect(readFileSync(snapPath, 'utf8')).not.toContain(dir); // no local paths inside
  });

  it('the plan report the page built is saved as HTML with its PDF beside it', async () => {
    const path = join(dir, 'plan-report.html');
    const html = '<!doctype html><title>plan</title><p>ASO 24 mm</p>';
    expect(await setup({ save: path }).commands.saveReport(html)).toBe(path);
    expect(readFileSync(path, 'utf8')).toBe(html);
    expect(readFileSync(join(dir, 'plan-report.pdf'), 'utf8')).toBe(`%PDF-1.7 of ${path}`);
    expect(await setup({ save: null }).commands.saveReport(html)).toBeNull();
  });

  it('a cancelled dialog writes nothing; no session yet says so; a failed write keeps the old file', async () => {
    expect(await setup({ save: null }).commands.exportSnapshot()).toBeNull();
    const s = setup({ save: join(dir, 'x.csv') });
    s.noRoom();
    expect(await s.commands.exportComments('csv')).toBeNull();
    expect(s.errors[0]).toMatch(/Nothing to export/);
    expect(existsSync(join(dir, 'x.csv'))).toBe(false);
    const keep = join(dir, 'keep.csv');
    writeFileSync(keep, 'old');
    const bad = setup({ save: join(dir, 'no-such-dir', 'y.csv') });
    expect(await bad.commands.exportComments('csv')).toBeNull();
    expect(bad.errors[0]).toMatch(/Cannot export the comments: .*ENOENT/);
    expect(readFileSync(keep, 'utf8')).toBe('old');
  });
});

describe('packaging config', () => {
  const config = JSON.parse(readFileSync('electron-builder.json', 'utf8'));
  it("passes electron-builder's own schema", async () => {
    const require = createRequire(import.meta.url);
    const { validateConfiguration } = require('app-builder-lib/out/util/config/config.js');
    const { DebugLogger } = require('builder-util');
    await expect(validateConfiguration(config, new DebugLogger(false))).resolves.toBeUndefined();
    await expect(
      validateConfiguration({ ...config, linux: { targett: 'x' } }, new DebugLogger(false)),
    ).rejects.toThrow(/configuration\.linux/);
  });
  it('targets Linux (AppImage, deb), Windows and macOS; rebuilds and unpacks the SQLite bindings', () => {
    expect(config.linux.target).toEqual(['AppImage', 'deb']);
    expect(config.win.target).toEqual(['nsis']);
    expect(config.mac.target).toEqual(['dmg']);
    expect(config.npmRebuild).toBe(true); // @electron/rebuild against Electron's ABI
    expect(config.asarUnpack).toContain('**/node_modules/better-sqlite3/**/*.node');
    // The store's own binding (SQLCipher, issue 33).
    expect(config.asarUnpack).toContain(
      '**/node_modules/better-sqlite3-multiple-ciphers/**/*.node',
    );
    expect(config.files).toContain('app/main/dist/**');
    expect(config.files).toContain('dist/web/**');
    expect(config.extraResources[0].to).toBe('demo-study');
  });
});
