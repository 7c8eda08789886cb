/**
 * The one IPC contract between the renderer and Electron main: `'domain:verb'` channels, the
 * argument checks main applies to every call (arguments come from a page, which is untrusted),
 * and the names the preload exposes (one function per channel, never raw ipcRenderer).
 * Pure: used by app/main (handlers), app/preload (the bridge) and tests.
 */
import { MAX_UPDATE_BYTES, ROOM_ID, ROOM_ID_RULE } from './limits.ts';

export interface IpcContract {
  /** Append a Yjs update to the room's log; resolves with its sequence number once durable. */
  'store:append': { args: [room: string, update: Uint8Array]; result: number };
  /** The room's document as one update. */
  'store:load': { args: [room: string]; result: Uint8Array };
  /** Merge the room's log into one row. */
  'store:compact': { args: [room: string]; result: { rowsBefore: number; rowsAfter: number } };
  /** Comments of a room as CSV or JSON text (the page offers it as a download). */
  'comments:export': { args: [room: string, format: 'csv' | 'json']; result: string };
  /** Search the room's comments (author or text). */
  'comments:search': {
    args: [room: string, text: string];
    result: { id: string; author: string; text: string; time: number; phase: number }[];
  };
  /** Recently opened studies (display names only). */
  'study:recent': { args: []; result: string[] };
}
export type Channel = keyof IpcContract;

export const CHANNELS = [
  'store:append',
  'store:load',
  'store:compact',
  'comments:export',
  'comments:search',
  'study:recent',
] as const satisfies readonly Channel[];

/** The preload's function name for a channel: 'store:append' → 'storeAppend'. */
export type BridgeName<C extends string> = C extends `${infer D}:${infer V}`
  ? `${D}${Capitalize<V>}`
  : never;
export const bridgeName = <C extends Channel>(c: C) =>
  c.replace(/:(\w)/, (_, ch: string) => ch.toUpperCase()) as BridgeName<C>;

/**
 * What the preload exposes as `window.atriumHost`, derived from the contract (one function per
 * channel, named by bridgeName): the preload builds it and the page calls it by this one type.
 */
export type HostBridge = { readonly kind: 'electron' } & {
  readonly [C in Channel as BridgeName<C>]: (
    ...args: IpcContract[C]['args']
  ) => Promise<IpcContract[C]['result']>;
};
/** Compile-time: CHANNELS lists every channel of the contract. */
export const EVERY_CHANNEL_LISTED: Exclude<Channel, (typeof CHANNELS)[number]> extends never
  ? true
  : never = true;

export class IpcArgumentError extends Error {}

const room = (v: unknown, what = 'room'): string => {
  if (typeof v !== 'string' || !ROOM_ID.test(v))
    throw new IpcArgumentError(`${what}: ${ROOM_ID_RULE}`);
  return v;
};
const bytes = (v: unknown): Uint8Array => {
  // Structured clone delivers a Uint8Array; anything else (arrays, objects with a length…) is
  // refused, as is one over the cap.
  if (!(v instanceof Uint8Array) || Object.getPrototypeOf(v) !== Uint8Array.prototype)
    throw new IpcArgumentError('update: bytes (Uint8Array) expected');
  if (v.length > MAX_UPDATE_BYTES)
    throw new IpcArgumentError(`update: ${v.length} bytes is over the ${MAX_UPDATE_BYTES}`);
  return v;
};
const text = (v: unknown, max: number, what: string): string => {
  if (typeof v !== 'string' || v.length > max)
    throw new IpcArgumentError(`${what}: a string of at most ${max} characters`);
  return v;
};

/** Check a call's arguments; returns them typed or throws IpcArgumentError. */
export function checkArgs<C extends Channel>(channel: C, args: unknown[]): IpcContract[C]['args'] {
  const n = {
    'store:append': 2,
    'store:load': 1,
    'store:compact': 1,
    'comments:export': 2,
    'comments:search': 2,
    'study:recent': 0,
  }[channel as Channel];
  if (n === undefined)
    throw new IpcArgumentError(`unknown channel ${String(channel).slice(0, 40)}`);
  if (args.length !== n) throw new IpcArgumentError(`${channel}: ${n} arguments expected`);
  switch (channel as Channel) {
    case 'store:append':
      return [room(args[0]), bytes(args[1])] as IpcContract[C]['args'];
    case 'store:load':
    case 'store:compact':
      return [room(args[0])] as IpcContract[C]['args'];
    case 'comments:export': {
      if (args[1] !== 'csv' && args[1] !== 'json')
        throw new IpcArgumentError("format: 'csv' or 'json'");
      return [room(args[0]), args[1]] as IpcContract[C]['args'];
    }
    case 'comments:search':
      return [room(args[0]), text(args[1], 200, 'search text')] as IpcContract[C]['args'];
    case 'study:recent':
      return [] as IpcContract[C]['args'];
  }
  throw new IpcArgumentError('unreachable');
}
