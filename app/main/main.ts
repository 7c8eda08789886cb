/**
 * Electron main: one secure window on the same renderer the browser build uses, served from the
 * atrium:// scheme (no file://, no remote content). The study opened is the demo phantom unless
 * --study=<dir> names another; File ▸ Open Study / Open Recent switch it (main validates the
 * package, points the scheme's /study/ root at it and reloads the page).
 */
import {
  app,
  BrowserWindow,
  dialog,
  ipcMain,
  Menu,
  net,
  protocol,
  safeStorage,
  session,
} from 'electron';
import { dirname, join, resolve, sep } from 'node:path';
import { openRegularInside } from '../../preprocess/studyFs.ts';
import type { Progress } from '../../preprocess/import/pipeline.ts';
import { CHANNELS, MENU_CHANNEL, type MenuEvent } from '../shared/ipc.ts';
import { IMPORT_PROGRESS_CHANNEL, type ImportProgress } from '../shared/pacsContract.ts';
import { openLibrary } from './library.ts';
import { createHandlers } from './ipc.ts';
import { createPacs } from './pacs.ts';
import { openPacsCredentials } from './pacsCredentials.ts';
import { openDesktopStore } from './desktopStore.ts';
import { openRecentStudies } from './recent.ts';
import { createCommands, type Dialogs } from './commands.ts';
import { menuTemplate } from './menu.ts';
import { fileURLToPath, pathToFileURL } from 'node:url';
import {
  APP_ORIGIN,
  APP_SCHEME,
  CONTENT_SECURITY_POLICY,
  isAllowedNavigation,
  isAllowedPermission,
  resolveAppRequest,
  secureWebPreferences,
} from './security.ts';

const here = dirname(fileURLToPath(import.meta.url));
const repo = join(here, '..', '..', '..');
const arg = (name: string) =>
  process.argv.find((a) => a.startsWith(`--${name}=`))?.slice(name.length + 3);
// Packaged: the renderer and the demo study ship in the app's resources (electron-builder.yml).
const roots: { web: string; study?: string } = {
  web: join(repo, 'dist', 'web'),
  study: arg('study') ?? (app.isPackaged ? join(process.resourcesPath, 'demo-study') : undefined),
};

protocol.registerSchemesAsPrivileged([
  {
    scheme: APP_SCHEME,
    privileges: { standard: true, secure: true, supportFetchAPI: true, stream: true },
  },
]);

// One instance: two would share one SQLite file with separate caches.
if (!app.requestSingleInstanceLock()) app.quit();
app.on('second-instance', () => {
  const w = BrowserWindow.getAllWindows()[0];
  if (w?.isMinimized()) w.restore();
  w?.focus();
});

app.on('web-contents-created', (_e, contents) => {
  contents.on('will-navigate', (event, url) => {
    if (!isAllowedNavigation(url)) event.preventDefault();
  });
  contents.on('will-redirect', (event, url) => {
    if (!isAllowedNavigation(url)) event.preventDefault();
  });
  contents.on('will-attach-webview', (event) => event.preventDefault());
  contents.setWindowOpenHandler(() => ({ action: 'deny' }));
});

app.whenReady().then(() => {
  session.defaultSession.setPermissionRequestHandler((_wc, permission, callback) =>
    callback(isAllowedPermission(permission)),
  );
  session.defaultSession.setPermissionCheckHandler((_wc, permission) =>
    isAllowedPermission(permission),
  );
  // No USB, HID or serial device, and no chooser for one.
  session.defaultSession.setDevicePermissionHandler(() => false);
  for (const ev of ['select-hid-device', 'select-serial-port', 'select-usb-device'] as const)
    session.defaultSession.on(ev as 'select-hid-device', (event, _details, callback) => {
      event.preventDefault();
      (callback as (id?: string) => void)();
    });
  protocol.handle(APP_SCHEME, async (request) => {
    const file = resolveAppRequest(request.url, roots);
    if (!file) return new Response('not found', { status: 404 });
    // Regular files inside their root only: no symbolic link out, no FIFO to hang on.
    const study = roots.study && file.startsWith(resolve(roots.study) + sep);
    const root = study ? roots.study! : roots.web;
    try {
      await (await openRegularInside(root, file)).close();
    } catch {
      return new Response('not found', { status: 404 });
    }
    const res = await net.fetch(pathToFileURL(file).toString());
    const headers = new Headers(res.headers);
    headers.set('Content-Security-Policy', CONTENT_SECURITY_POLICY);
    headers.set('X-Content-Type-Options', 'nosniff');
    return new Response(res.body, { status: res.status, headers });
  });
  // The local store (WAL, synchronous=FULL; encrypted, its key sealed by the OS keychain, or in
  // memory for this run where it cannot be: `storeNotice` says why), recent studies and the IPC
  // contract's handlers.
  const { store, notice: storeNotice } = openDesktopStore(app.getPath('userData'), safeStorage);
  const recent = openRecentStudies(join(app.getPath('userData'), 'recent-studies.json'));
  if (recent.problem) console.warn(`recent studies: ${recent.problem}`);
  let activeRoom: string | null = null;
  // An import's progress (File ▸ Import's, Open from PACS's): the window's bar and title, and
  // the page. Reset when the import ends (onImporting below).
  const showProgress = (p: Progress) => {
    win.setProgressBar(p.fraction < 1 ? p.fraction : -1);
    win.setTitle(p.fraction < 1 ? `Atrium — importing: ${p.step}` : 'Atrium');
    const fraction = Math.min(1, Math.max(0, p.fraction || 0));
    win.webContents.send(IMPORT_PROGRESS_CHANNEL, {
      step: p.step.slice(0, 200),
      fraction,
    } satisfies ImportProgress);
  };
  // DICOMweb credentials per server: sealed by the OS keychain (Electron's safeStorage).
  const pacs = createPacs({
    credentials: openPacsCredentials(
      join(app.getPath('userData'), 'pacs-credentials.json'),
      safeStorage,
    ),
    imports: {
      importTo: (title, name, run) => commands.importTo(title, name, run),
      cancelImport: () => commands.cancelImport(),
      isImporting: () => commands.isImporting(),
    },
    onProgress: showProgress,
  });
  const handlers = createHandlers({
    store,
    library: openLibrary(join(app.getPath('userData'), 'library')),
    recent: () => recent.list().map((r) => r.label),
    onLoad: (room) => (activeRoom = room),
    saveReport: (html) => commands.saveReport(html),
    pacs,
  });
  for (const channel of CHANNELS) ipcMain.handle(channel, handlers[channel]);
  app.on('will-quit', () => store.close());
  const win = new BrowserWindow({
    width: 1400,
    height: 900,
    title: 'Atrium',
    backgroundColor: '#0b0d10',
    webPreferences: secureWebPreferences(join(here, 'preload.cjs')),
  });
  if (storeNotice) {
    console.warn(`local store: ${storeNotice}`);
    void dialog.showMessageBox(win, {
      type: 'warning',
      title: 'Atrium',
      message: 'Comments and edits are not saved on this computer in this run',
      detail: `${storeNotice}.`,
    });
  }
  const pickPackageFolder = async (title: string, defaultName: string) => {
    const out = await dialog.showSaveDialog(win, {
      title,
      defaultPath: join(app.getPath('documents'), defaultName),
    });
    return out.canceled || !out.filePath ? null : out.filePath;
  };
  const dialogs: Dialogs = {
    pickFolder: async (title) => {
      const r = await dialog.showOpenDialog(win, { title, properties: ['openDirectory'] });
      return r.canceled ? null : (r.filePaths[0] ?? null);
    },
    savePath: async (title, defaultName, ext) => {
      const r = await dialog.showSaveDialog(win, {
        title,
        defaultPath: join(app.getPath('documents'), defaultName),
        filters: [{ name: ext.toUpperCase(), extensions: [ext] }],
      });
      return r.canceled ? null : (r.filePath ?? null);
    },
    showError: (title, message) => dialog.showErrorBox(title, message),
    pickImport: async () => {
      const mr = await dialog.showOpenDialog(win, {
        title: 'Import: the MR (a DICOM cine folder, or NIfTI / NRRD / MetaImage files)',
        properties: ['openFile', 'openDirectory', 'multiSelections'],
      });
      if (mr.canceled || !mr.filePaths.length) return null;
      const us = await dialog.showOpenDialog(win, {
        title: 'Import: the ultrasound volumes, in phase order (cancel for none)',
        properties: ['openFile', 'multiSelections'],
      });
      const labels = await dialog.showOpenDialog(win, {
        title: 'Import: the end-diastolic label map (cancel for none)',
        properties: ['openFile'],
      });
      const out = await pickPackageFolder(
        'Import: where to write the study package (a new folder)',
        'atrium-study',
      );
      if (!out) return null;
      return {
        mr: mr.filePaths,
        us: us.canceled ? [] : us.filePaths,
        labels: labels.canceled ? undefined : labels.filePaths[0],
        out,
      };
    },
    pickPackageFolder,
    // Electron has no number prompt: the common resting rates as buttons, none preselected.
    askHeartRate: async (problem) => {
      const rates = [50, 60, 70, 80, 90, 100, 110, 120];
      const r = await dialog.showMessageBox(win, {
        type: 'question',
        title: 'Import: the patient’s heart rate',
        message: 'The files carry no heart rate. What was the patient’s, during the scan?',
        detail: `${problem}\n\nAnother rate: import from the command line with --bpm N.`,
        buttons: [...rates.map((b) => `${b} bpm`), 'Cancel'],
        cancelId: rates.length,
        defaultId: rates.length,
      });
      return rates[r.response] ?? null;
    },
  };
  const commands = createCommands({
    store,
    recent,
    dialogs,
    activeRoom: () => activeRoom,
    showStudy: (dir) => {
      roots.study = dir;
      activeRoom = null;
      win.webContents.reload();
      buildMenu();
    },
    onImporting: (running) => {
      if (!running) {
        win.setProgressBar(-1);
        win.setTitle('Atrium');
      }
      buildMenu();
    },
    printToPdf: async (htmlPath) => {
      // An offscreen window with no script and no preload: the report is static HTML.
      const w = new BrowserWindow({
        show: false,
        webPreferences: { sandbox: true, contextIsolation: true, javascript: false },
      });
      try {
        await w.loadFile(htmlPath);
        return await w.webContents.printToPDF({ printBackground: true, pageSize: 'A4' });
      } finally {
        w.destroy();
      }
    },
  });
  if (roots.study) commands.setInitial(roots.study);
  const buildMenu = () =>
    Menu.setApplicationMenu(
      Menu.buildFromTemplate(
        menuTemplate(
          recent.list(),
          {
            openStudy: () => void commands.openStudy(),
            importStudy: () => void commands.importStudy(showProgress),
            cancelImport: () => void commands.cancelImport(),
            openRecent: (path) => void commands.openRecent(path).then(buildMenu),
            clearRecent: () => {
              recent.clear();
              buildMenu();
            },
            exportComments: (format) => void commands.exportComments(format),
            exportSnapshot: () => void commands.exportSnapshot(),
            planReport: () => win.webContents.send(MENU_CHANNEL, 'plan-report' satisfies MenuEvent),
          },
          process.platform,
          commands.isImporting(),
        ),
      ),
    );
  buildMenu();
  // The signaling server a new session uses (an invite names its own); ws/wss only.
  const signal = arg('signal');
  const params = new URLSearchParams();
  if (signal && /^wss?:\/\/[^\s?#]+$/.test(signal)) params.set('signal', signal);
  // Further relays for the invites this window makes (comma-separated ws/wss URLs).
  const relays = arg('relays');
  if (relays && /^(wss?:\/\/[^\s?#,]+)(,wss?:\/\/[^\s?#,]+)*$/.test(relays))
    params.set('relays', relays);
  // The smoke test's probe (window.__atrium), never in a packaged app.
  if (arg('probe') === '1' && !app.isPackaged) params.set('probe', '1');
  const query = params.toString() ? `?${params.toString()}` : '';
  void win.loadURL(`${APP_ORIGIN}/index.html${query}`);
});

app.on('window-all-closed', () => app.quit());
