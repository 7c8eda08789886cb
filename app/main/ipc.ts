/**
 * IPC handlers of main, one per channel of the contract (app/shared/ipc.ts). Every call is
 * checked before anything happens: the sender must be the top frame of one of our windows,
 * loaded from the app origin; the arguments must pass the contract's checks. A refused call
 * throws (the page sees a rejected promise) and has no side effect. Plain functions: vitest
 * runs them against a real store; main.ts registers them with ipcMain.handle.
 */
import {
  checkArgs,
  CHANNELS,
  IpcArgumentError,
  type Channel,
  type IpcContract,
} from '../shared/ipc.ts';
import { APP_ORIGIN } from './security.ts';
import type { Library } from './library.ts';
import type { Pacs } from './pacs.ts';
import type { Store } from './store.ts';

/** What main knows about the caller of an IPC invoke (a subset of IpcMainInvokeEvent). */
export interface IpcCaller {
  senderFrame: { url: string; parent: unknown } | null;
}

export class IpcSenderError extends Error {}

/** The caller must be a top-level frame on atrium://app. */
export function checkSender(e: IpcCaller): void {
  const f = e.senderFrame;
  if (!f) throw new IpcSenderError('refused: no sender frame');
  let origin = '';
  try {
    const u = new URL(f.url);
    origin = `${u.protocol}//${u.host}`; // URL.origin is "null" for a custom scheme
  } catch {
    /* refused below */
  }
  if (origin !== APP_ORIGIN || f.parent !== null)
    throw new IpcSenderError('refused: not the application window');
}

export type Handlers = {
  [C in Channel]: (e: IpcCaller, ...args: unknown[]) => Promise<IpcContract[C]['result']>;
};

export function createHandlers(deps: {
  store: Store;
  library: Library;
  recent: () => string[];
  /** The window loaded this room (main's menu exports it). */
  onLoad?: (room: string) => void;
  /** Save the plan report (asks where; writes the HTML and its PDF). */
  saveReport?: (html: string) => Promise<string | null>;
  /** Open from PACS (pacs.ts): DICOMweb through main, the credentials held there. */
  pacs?: Pacs;
}): Handlers {
  const wrap =
    <C extends Channel>(
      c: C,
      fn: (
        ...a: IpcContract[C]['args']
      ) => IpcContract[C]['result'] | Promise<IpcContract[C]['result']>,
    ) =>
    async (e: IpcCaller, ...args: unknown[]) => {
      checkSender(e);
      const typed = checkArgs(c, args);
      return fn(...typed);
    };
  const pacs = () => {
    if (!deps.pacs) throw new IpcArgumentError('pacs: this window cannot reach a PACS');
    return deps.pacs;
  };
  const h: Handlers = {
    'store:append': wrap('store:append', (room, update) => deps.store.append(room, update)),
    'store:load': wrap('store:load', (room) => {
      const doc = deps.store.load(room);
      deps.onLoad?.(room);
      return doc;
    }),
    'store:compact': wrap('store:compact', (room) => deps.store.compact(room)),
    'comments:export': wrap('comments:export', (room, f) => deps.store.exportComments(room, f)),
    'comments:search': wrap('comments:search', (room, t) =>
      deps.store.search(room, t).map(({ id, author, text, time, phase }) => ({
        id,
        author,
        text,
        time,
        phase,
      })),
    ),
    'study:recent': wrap('study:recent', () => deps.recent().slice(0, 20)),
    'library:list': wrap('library:list', () => deps.library.list()),
    'library:free': wrap('library:free', () => deps.library.free()),
    'library:read': wrap('library:read', (id, path) => deps.library.read(id, path)),
    'library:keep': wrap('library:keep', (id, path, bytes) => {
      deps.library.keep(id, path, bytes);
      return true as const;
    }),
    'library:mark': wrap('library:mark', (id, bytes, complete) => {
      deps.library.mark(id, bytes, complete);
      return true as const;
    }),
    'library:remove': wrap('library:remove', (id) => {
      deps.library.remove(id);
      return true as const;
    }),
    'report:save': async (e, ...args) => {
      checkSender(e);
      const [html] = checkArgs('report:save', args);
      if (!deps.saveReport) throw new IpcArgumentError('report: this window cannot save files');
      return deps.saveReport(html);
    },
    'pacs:servers': wrap('pacs:servers', () => pacs().servers()),
    'pacs:remember': wrap('pacs:remember', (url, c, keep) => pacs().remember(url, c, keep)),
    'pacs:forget': wrap('pacs:forget', (url) => pacs().forget(url)),
    'pacs:search': wrap('pacs:search', (url, q) => pacs().search(url, q)),
    'pacs:series': wrap('pacs:series', (url, study) => pacs().series(url, study)),
    'pacs:import': wrap('pacs:import', (url, study, series, label) =>
      pacs().import(url, study, series, label),
    ),
    'pacs:source': wrap('pacs:source', (url, study, series) => pacs().source(url, study, series)),
    'pacs:store': wrap('pacs:store', (url, study, files) => pacs().store(url, study, files)),
    'import:cancel': wrap('import:cancel', () => deps.pacs?.cancel() ?? false),
  };
  for (const c of CHANNELS) if (!h[c]) throw new IpcArgumentError(`no handler for ${c}`);
  return h;
}
