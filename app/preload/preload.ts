/**
 * Preload bridge (sandboxed, CommonJS). It exposes one named, frozen object with one function
 * per channel of the IPC contract (app/shared/ipc.ts) — never raw ipcRenderer, never a generic
 * "send anything" function. Main checks the sender and every argument again.
 */
import { contextBridge, ipcRenderer } from 'electron';
import { bridgeName, CHANNELS, type HostBridge } from '../shared/ipc.ts';

const api = Object.fromEntries([
  ['kind', 'electron'],
  ...CHANNELS.map((channel) => [
    bridgeName(channel),
    (...args: unknown[]) => ipcRenderer.invoke(channel, ...args),
  ]),
]) as HostBridge; // one entry per channel of the contract, by construction
contextBridge.exposeInMainWorld('atriumHost', Object.freeze(api));
