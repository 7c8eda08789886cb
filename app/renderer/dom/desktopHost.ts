/**
 * The Electron preload's bridge on `window` (its type `HostBridge` derived from the IPC
 * contract), chosen once when the page loads; null in the browser build. Persistence, the study
 * library, the report and the boot read it here, so none of them reaches into another's room.
 */
import type { HostBridge } from '../../shared/ipc.ts';

const HOST: HostBridge | null = (() => {
  const h = (window as unknown as { atriumHost?: HostBridge }).atriumHost;
  return h?.kind === 'electron' && typeof h.storeAppend === 'function' ? h : null;
})();

/** The Electron window's preload bridge is there (the host is chosen once, when this loads). */
export const isDesktopHost = () => HOST !== null;
/** The preload's bridge, or null in the browser build. */
export const desktopHost = () => HOST;
