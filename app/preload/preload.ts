/**
 * Preload bridge (sandboxed, CommonJS). It exposes one named, frozen object with one function
 * per channel of the IPC contract (app/shared/ipc.ts) — never raw ipcRenderer, never a generic
 * "send anything" function. Main checks the sender and every argument again.
 */
import { contextBridge, ipcRenderer } from 'electron';
import { bridgeName, CHANNELS } from '../shared/ipc.ts';

const api: Record<string, unknown> = { kind: 'electron' };
for (const channel of CHANNELS)
  api[bridgeName(channel)] = (...args: unknown[]) => ipcRenderer.invoke(channel, ...args);
contextBridge.exposeInMainWorld('atriumHost', Object.freeze(api));
