/**
 * Electron main: one secure window on the same renderer the browser build uses, served from the
 * atrium:// scheme (no file://, no remote content). The study opened is the demo phantom unless
 * --study=<dir> names another.
 */
import { app, BrowserWindow, ipcMain, net, protocol, session } from 'electron';
import { basename, dirname, join } from 'node:path';
import { CHANNELS } from '../shared/ipc.ts';
import { createHandlers } from './ipc.ts';
import { openStore } from './store.ts';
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
const roots = { web: join(repo, 'dist', 'web'), study: arg('study') };

protocol.registerSchemesAsPrivileged([
  {
    scheme: APP_SCHEME,
    privileges: { standard: true, secure: true, supportFetchAPI: true, stream: true },
  },
]);

app.on('web-contents-created', (_e, contents) => {
  contents.on('will-navigate', (event, url) => {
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
  protocol.handle(APP_SCHEME, async (request) => {
    const file = resolveAppRequest(request.url, roots);
    if (!file) return new Response('not found', { status: 404 });
    const res = await net.fetch(pathToFileURL(file).toString());
    const headers = new Headers(res.headers);
    headers.set('Content-Security-Policy', CONTENT_SECURITY_POLICY);
    headers.set('X-Content-Type-Options', 'nosniff');
    return new Response(res.body, { status: res.status, headers });
  });
  // The local store (WAL, synchronous=FULL) and the IPC contract's handlers.
  const store = openStore(join(app.getPath('userData'), 'atrium.sqlite'));
  const recent: string[] = roots.study ? [basename(roots.study)] : [];
  const handlers = createHandlers({ store, recent: () => recent });
  for (const channel of CHANNELS) ipcMain.handle(channel, handlers[channel]);
  app.on('will-quit', () => store.close());
  const win = new BrowserWindow({
    width: 1400,
    height: 900,
    title: 'Atrium',
    backgroundColor: '#0b0d10',
    webPreferences: secureWebPreferences(join(here, 'preload.cjs')),
  });
  win.removeMenu();
  // The signaling server a new session uses (an invite names its own); ws/wss only.
  const signal = arg('signal');
  const query =
    signal && /^wss?:\/\/[^\s?#]+$/.test(signal) ? `?signal=${encodeURIComponent(signal)}` : '';
  void win.loadURL(`${APP_ORIGIN}/index.html${query}`);
});

app.on('window-all-closed', () => app.quit());
