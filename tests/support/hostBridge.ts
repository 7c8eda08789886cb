/**
 * The preload's bridge (`window.atriumHost`, app/preload/preload.ts) over main's real IPC
 * handlers, for Node tests of the desktop page's side (app/renderer/import/pacsDesktop.ts):
 * each call's arguments and result are structured-cloned, as Electron's invoke does, and a
 * refusal reaches the page as Electron words it — "Error invoking remote method '<channel>':
 * <Name>: <message>". It stands in for the transport only (Electron cannot run here); the
 * handlers, their checks and everything behind them are the real ones.
 */
import type { Handlers } from '../../app/main/ipc.ts';
import { bridgeName, CHANNELS, type HostBridge } from '../../app/shared/ipc.ts';
import { APP_CALLER } from './ipcCaller.ts';

/** The bridge over `handlers`; main's two listeners (menu, import progress) hear nothing. */
export function hostBridge(handlers: Handlers): HostBridge {
  const calls = CHANNELS.map((c) => [
    bridgeName(c),
    async (...args: unknown[]) => {
      try {
        return structuredClone(await handlers[c](APP_CALLER, ...structuredClone(args)));
      } catch (e) {
        throw new Error(`Error invoking remote method '${c}': ${String(e)}`);
      }
    },
  ]);
  return Object.fromEntries([
    ['kind', 'electron'],
    ['onMenu', () => undefined],
    ['onImportProgress', () => undefined],
    ...calls,
  ]) as HostBridge;
}
