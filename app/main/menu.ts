/**
 * The application menu as data: a pure function of what main knows (recent studies, platform)
 * to Electron's menu template, with the actions injected. vitest checks the structure and that
 * every item does what it says; main.ts builds it with Menu.buildFromTemplate and rebuilds it
 * when the recent list changes.
 */
import type { MenuItemConstructorOptions } from 'electron';
import type { RecentStudy } from './recent.ts';

export interface MenuActions {
  openStudy(): void;
  importStudy(): void;
  cancelImport(): void;
  openRecent(path: string): void;
  clearRecent(): void;
  exportComments(format: 'csv' | 'json'): void;
  exportSnapshot(): void;
  /** Ask the page for the plan report (it measures and renders; main saves). */
  planReport(): void;
}

export function menuTemplate(
  recent: readonly RecentStudy[],
  act: MenuActions,
  platform: NodeJS.Platform = process.platform,
  importing = false,
): MenuItemConstructorOptions[] {
  const mac = platform === 'darwin';
  const recentItems: MenuItemConstructorOptions[] = recent.length
    ? [
        ...recent.map((r, i) => ({
          label: `${i + 1}  ${r.label}`.replace(/&/g, '&&'),
          click: () => act.openRecent(r.path),
        })),
        { type: 'separator' as const },
        { label: 'Clear Recent', click: () => act.clearRecent() },
      ]
    : [{ label: 'No recent studies', enabled: false }];
  const file: MenuItemConstructorOptions = {
    label: '&File',
    submenu: [
      { label: 'Open Study…', accelerator: 'CmdOrCtrl+O', click: () => act.openStudy() },
      {
        label: 'Import…',
        accelerator: 'CmdOrCtrl+I',
        enabled: !importing,
        click: () => act.importStudy(),
      },
      { label: 'Cancel Import', enabled: importing, click: () => act.cancelImport() },
      { label: 'Open Recent', submenu: recentItems },
      { type: 'separator' },
      {
        label: 'Export Comments',
        submenu: [
          { label: 'As CSV…', click: () => act.exportComments('csv') },
          { label: 'As JSON…', click: () => act.exportComments('json') },
        ],
      },
      { label: 'Export Session Snapshot…', click: () => act.exportSnapshot() },
      { label: 'Plan Report…', accelerator: 'CmdOrCtrl+P', click: () => act.planReport() },
      { type: 'separator' },
      mac ? { role: 'close' } : { role: 'quit' },
    ],
  };
  const edit: MenuItemConstructorOptions = {
    label: '&Edit',
    // Text editing in fields; scene undo is the page's own (Ctrl+Z outside a field).
    submenu: [{ role: 'cut' }, { role: 'copy' }, { role: 'paste' }, { role: 'selectAll' }],
  };
  const view: MenuItemConstructorOptions = {
    label: '&View',
    submenu: [
      { role: 'resetZoom' },
      { role: 'zoomIn' },
      { role: 'zoomOut' },
      { type: 'separator' },
      { role: 'togglefullscreen' },
    ],
  };
  return [...(mac ? [{ role: 'appMenu' as const }] : []), file, edit, view];
}
