/**
 * Preload bridge (sandboxed, CommonJS). It exposes one named, frozen object with one function
 * per channel of the IPC contract (app/shared/ipc.ts) — never raw ipcRenderer, never a generic
 * "send anything" function — and two listeners of main: `onMenu`, which passes main's menu
 * commands (names from a fixed list, no arguments) to the page, and `onImportProgress`, a
 * running import's `{ step, fraction }` (that shape only). Main checks the sender and every
 * argument again.
 */
import { contextBridge, ipcRenderer } from 'electron';
import {
  bridgeName,
  CHANNELS,
  MENU_CHANNEL,
  MENU_EVENTS,
  type HostBridge,
  type MenuEvent,
} from '../shared/ipc.ts';
import {
  IMPORT_PROGRESS_CHANNEL,
  isImportProgress,
  type ImportProgress,
} from '../shared/pacsContract.ts';

/** Menu commands from main: only the names of MENU_EVENTS pass, nothing else travels. */
const onMenu = (fn: (command: MenuEvent) => void) =>
  void ipcRenderer.on(MENU_CHANNEL, (_e, command: unknown) => {
    if ((MENU_EVENTS as readonly unknown[]).includes(command)) fn(command as MenuEvent);
  });

/** An import's progress from main: `{ step, fraction }` passes, copied; nothing else does. */
const onImportProgress = (fn: (p: ImportProgress) => void) =>
  void ipcRenderer.on(IMPORT_PROGRESS_CHANNEL, (_e, p: unknown) => {
    if (isImportProgress(p)) fn({ step: p.step, fraction: p.fraction });
  });

const api = Object.fromEntries([
  ['kind', 'electron'],
  ['onMenu', onMenu],
  ['onImportProgress', onImportProgress],
  ...CHANNELS.map((channel) => [
    bridgeName(channel),
    (...args: unknown[]) => ipcRenderer.invoke(channel, ...args),
  ]),
]) as HostBridge; // one entry per channel of the contract, by construction
contextBridge.exposeInMainWorld('atriumHost', Object.freeze(api));
