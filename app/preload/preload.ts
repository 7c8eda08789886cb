/**
 * Preload bridge (sandboxed, CommonJS). It exposes one named, frozen object and never raw
 * ipcRenderer. The IPC contract (open study, import, export…) arrives with the desktop issue;
 * for now the page only learns that it runs in the desktop host.
 */
import { contextBridge } from 'electron';

contextBridge.exposeInMainWorld('atriumHost', Object.freeze({ kind: 'electron' as const }));
