/**
 * The desktop's PACS (issue 32; pacsAccess.ts is the interface): every call goes to main through
 * the preload's functions (app/shared/ipc.ts `pacs:*`), because the window's CSP lets the page
 * reach only its own origin and main holds the credentials — given once (`pacsRemember`, the OS
 * keychain or this session), never kept by the page, never sent back. Servers are absolute
 * http(s) URLs (main refuses `/pacs`: it has no page origin to resolve them against). The
 * import runs on main's import thread: progress arrives through `onImportProgress`, Cancel is
 * `importCancel`, and an import that opens reloads the window with the package.
 *
 * It cannot run here (no Electron binary): it is kept to calls and words, and typechecked
 * against the contract.
 */
import type { HostBridge } from '../../shared/ipc.ts';
import {
  checkServerUrl,
  type ImportProgress,
  type PacsImportOutcome,
} from '../../shared/pacsContract.ts';
import type { OpenEnd, PacsAccess } from './pacsAccess.ts';

/** Electron's wrapping of a handler's rejection: the channel, then the error's name. */
const REMOTE = /^Error invoking remote method '[^']+': (\w+: )?/;
/** A rejected call's message as main wrote it (it names the server, never a credential). */
export const mainMessage = (e: unknown) =>
  (e instanceof Error ? e.message : String(e)).replace(REMOTE, '');
const call = async <T>(f: () => Promise<T>): Promise<T> => {
  try {
    return await f();
  } catch (e) {
    throw new Error(mainMessage(e));
  }
};

/** How main's import ended, in the section's words. */
const ENDS: Record<PacsImportOutcome, OpenEnd> = {
  opened: { say: 'Imported; opening…' }, // main reloads the window with the package
  'not opened': { say: 'Imported, but the package could not be opened (main said why).' },
  cancelled: {
    say: 'Import cancelled; the instances that arrived whole are kept: Retrieve again fetches only the rest.',
  },
  'no folder': { say: 'No folder chosen: nothing was imported.' },
  busy: {
    refuse:
      'Another import is running (File ▸ Import or Open from PACS): wait for it, or cancel it.',
  },
};

export function desktopPacs(host: HostBridge): PacsAccess {
  // The preload's listener cannot be removed: one for the page, passed to the running import.
  let progress: ((p: ImportProgress) => void) | null = null;
  host.onImportProgress((p) => progress?.(p));
  const servers = () => call(() => host.pacsServers());
  return {
    credentials: {
      where: 'main',
      servers,
      forget: (url) => call(() => host.pacsForget(url)),
    },
    placeholder: 'https://pacs.example/dicom-web',
    serverUrl(typed) {
      try {
        return { url: checkServerUrl(typed.trim()) };
      } catch (e) {
        return { problem: mainMessage(e) };
      }
    },
    defaultServer: () =>
      servers().then(
        (s) => s[0]?.server ?? null,
        () => null,
      ),
    async useCredentials(url, c, keep) {
      if (c) await call(() => host.pacsRemember(url, c, keep));
    },
    search: (url, q) => call(() => host.pacsSearch(url, q)),
    series: (url, study) => call(() => host.pacsSeries(url, study)),
    async open(url, study, picked, label, say) {
      const series = Object.values(picked).flatMap((s) => (s ? [s.seriesInstanceUid] : []));
      progress = (p) => say(`${p.step} — ${Math.round(p.fraction * 100)} %`, p.fraction);
      try {
        // The label is the study's description (the PACS's text): no control character travels.
        // eslint-disable-next-line no-control-regex -- control characters are what it replaces
        const name = label.replace(/[\u0000-\u001f\u007f]/g, ' ');
        return ENDS[await call(() => host.pacsImport(url, study, series, name))];
      } catch (e) {
        return { refuse: mainMessage(e) };
      } finally {
        progress = null;
      }
    },
    cancel: () => void host.importCancel().catch(() => false),
    destination: (url) => ({
      name: url, // main's key for it: origin and path, as the messages name it
      readSource: (study, series) => call(() => host.pacsSource(url, study, series)),
      async store(study, files) {
        // Only what the channel takes: the name, the bytes, the SOP Instance UID.
        const plain = files.map(({ name, bytes, sopInstanceUid }) => ({
          name,
          bytes,
          sopInstanceUid,
        }));
        await call(() => host.pacsStore(url, study, plain));
      },
    }),
  };
}
