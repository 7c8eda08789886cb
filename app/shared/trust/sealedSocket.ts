/**
 * A sealing WebSocket for y-websocket's `WebSocketPolyfill` option: y-websocket speaks its
 * protocol as usual, and every frame it sends leaves sealed (frames.ts); every frame that
 * arrives is opened and checked before y-websocket sees it. So the relay forwards only
 * ciphertext and y-websocket never reads a frame that failed a check.
 *
 * The relay is blind, so it cannot answer a sync request itself: a joiner's request (marked
 * HELLO, the first on its connection) reaches every member, the editors answer it with what the
 * joiner lacks, and each member also asks the joiner back (`onHello`), so what the joiner wrote
 * offline reaches them too. Frames are sealed and opened strictly in order on each socket.
 * To a relay that checks them (level 3, relayControl.ts), an editor's document frames go signed
 * for the relay as well, so that nobody without the write key puts one in the room.
 */
import {
  audienceFrame,
  CONTROL_LOG,
  CONTROL_MEMBERS,
  CONTROL_VERSION_BYTE,
  RELAY_LEVEL_SIGNED_UPDATES,
  RELAY_LEVEL_SNAPSHOTS,
  RELAY_PROTOCOLS,
  relayLevelOf,
  signedSnapshotFrame,
  snapshotFrame,
  snapshotSignedBytes,
  writerOf,
} from './relayControl.ts';
import { FRAME_KINDS } from './keys.ts';
import { kindOf, type FrameCodec } from './frames.ts';

/** The part of a WebSocket (the browser's, or the `ws` package's) this class uses. */
export interface SocketLike {
  binaryType: string;
  readonly readyState: number;
  readonly bufferedAmount: number;
  /** The subprotocol the handshake agreed on ('' for none). */
  readonly protocol: string;
  send(data: Uint8Array): void;
  close(code?: number, reason?: string): void;
  onopen: ((ev: unknown) => void) | null;
  onclose: ((ev: unknown) => void) | null;
  onerror: ((ev: unknown) => void) | null;
  onmessage: ((ev: { data: unknown }) => void) | null;
}
export type SocketClass = new (url: string, protocols?: string | string[]) => SocketLike;

export interface SealedSocketHooks {
  /** A frame refused (does not open, unsigned update, …): counted by the caller, never used. */
  refused(why: string): void;
  /** Another member has just joined: ask it for what it has (a sync request on `socket`). */
  hello(socket: SocketLike): void;
  /** Any frame arrived (the relay's keepalive too): y-websocket's watchdog is fed from this. */
  alive(): void;
  /** The relay's member count for this room. */
  members(n: number): void;
  /** A study-transfer message (peerTransfer.ts), opened; y-websocket never sees these. */
  study?(message: Uint8Array): void;
  /**
   * This member is a viewer in a large room: its presence goes sealed as audience presence, and
   * other viewers' audience presence is dropped unopened (keys.ts FRAME_KINDS.audience).
   */
  audience?(): boolean;
  /** The number of document frames in the room's stream (a relay on Redis says it). */
  log?(frames: number, socket: SealedSocketLike): void;
}

/** What the relay provider uses of a sealing socket beyond SocketLike. */
export interface SealedSocketLike extends SocketLike {
  sendSealed(message: Uint8Array): Promise<void>;
  /** Seal `message` (one document update) and give it to the relay as the room's snapshot. */
  sendSnapshot(message: Uint8Array, maxFrameBytes: number): Promise<boolean>;
  /** When this socket opened (ms, Date.now), or null while connecting. */
  readonly openedAt: number | null;
}

/**
 * Relay endpoints to fail over between: the socket y-websocket opens goes to the current one;
 * a socket that closes moves the next to be opened to the following endpoint (y-websocket's own
 * backoff paces the retries), so a relay process that dies sends its members to another.
 */
export function endpointRotation(endpoints: readonly string[]) {
  let current = 0;
  return {
    url(requested: string): string {
      const base = endpoints.find((e) => requested.startsWith(e));
      if (!base || endpoints.length < 2) return requested;
      return endpoints[current]! + requested.slice(base.length);
    },
    failed(): void {
      current = (current + 1) % endpoints.length;
    },
    get current() {
      return endpoints[current]!;
    },
  };
}

const toBytes = (data: unknown): Uint8Array | null =>
  data instanceof ArrayBuffer
    ? new Uint8Array(data)
    : ArrayBuffer.isView(data)
      ? new Uint8Array(data.buffer, data.byteOffset, data.byteLength)
      : null;

export function sealedSocketClass(
  Base: SocketClass,
  codec: FrameCodec,
  hooks: SealedSocketHooks,
  rotation?: ReturnType<typeof endpointRotation>,
): SocketClass {
  /** Whether the room's name carries the writer (so a relay of level 3 checks its updates). */
  const namesWriter = writerOf(codec.relayRoom) !== null;
  return class SealedSocket implements SealedSocketLike {
    static readonly CONNECTING = 0;
    static readonly OPEN = 1;
    static readonly CLOSING = 2;
    static readonly CLOSED = 3;
    readonly CONNECTING = 0;
    readonly OPEN = 1;
    readonly CLOSING = 2;
    readonly CLOSED = 3;
    binaryType = 'arraybuffer';
    onopen: SocketLike['onopen'] = null;
    onclose: SocketLike['onclose'] = null;
    onerror: SocketLike['onerror'] = null;
    onmessage: SocketLike['onmessage'] = null;
    private readonly ws: SocketLike;
    private out: Promise<void> = Promise.resolve();
    private inq: Promise<void> = Promise.resolve();
    private studyq: Promise<void> = Promise.resolve();
    private helloSent = false;
    /** What the relay understands, from the handshake (0: a relay of an older build). */
    private relayLevel = 0;
    /** Whether the relay sends this member audience presence (it does until told otherwise). */
    private takesAudience = true;
    openedAt: number | null = null;

    constructor(url: string, protocols?: string | string[]) {
      const asked = typeof protocols === 'string' ? [protocols] : (protocols ?? []);
      this.ws = new Base(rotation ? rotation.url(url) : url, [...asked, ...RELAY_PROTOCOLS]);
      this.ws.binaryType = 'arraybuffer';
      this.ws.onopen = (ev) => {
        this.openedAt = Date.now();
        this.relayLevel = relayLevelOf(this.ws.protocol);
        this.onopen?.(ev);
      };
      this.ws.onclose = (ev) => {
        // Closed (a relay that died, or y-websocket's watchdog on a silent one): the next
        // socket tries the next relay. Every endpoint serves the same rooms.
        rotation?.failed();
        this.onclose?.(ev);
      };
      this.ws.onerror = (ev) => this.onerror?.(ev);
      this.ws.onmessage = (ev) => this.receive(ev.data);
    }
    get readyState() {
      return this.ws.readyState;
    }
    get bufferedAmount() {
      return this.ws.bufferedAmount;
    }
    get protocol() {
      return this.ws.protocol;
    }
    send(data: Uint8Array | ArrayBuffer): void {
      const message = new Uint8Array(data instanceof ArrayBuffer ? data.slice(0) : data.slice());
      const hello = !this.helloSent && kindOf(message) === FRAME_KINDS.syncRequest;
      if (hello) this.helloSent = true;
      const audience = this.syncAudience();
      this.out = this.out
        .then(() => this.seal(message, { hello, audience }))
        .then((frame) => {
          if (frame && this.ws.readyState === 1) this.ws.send(frame);
        })
        .catch((e: Error) => hooks.refused(`could not seal a frame (${e.message})`));
    }
    /** Seal and send one message in order; resolves once the socket has it (the study transfer
     * paces itself by this and `bufferedAmount`). */
    sendSealed(message: Uint8Array): Promise<void> {
      const done = this.out.then(async () => {
        const frame = await this.seal(message);
        if (!frame || this.ws.readyState !== 1) throw new Error('the relay is not connected');
        this.ws.send(frame);
      });
      this.out = done.catch(() => undefined);
      return done;
    }
    async sendSnapshot(message: Uint8Array, maxFrameBytes: number): Promise<boolean> {
      let sent = false;
      const done = this.out.then(async () => {
        const frame = await codec.seal(message);
        if (!frame || this.ws.readyState !== 1 || frame.length > maxFrameBytes) return;
        if (this.relayLevel < RELAY_LEVEL_SNAPSHOTS) {
          // A relay of an older build: it knows only the unsigned snapshot.
          this.ws.send(snapshotFrame(frame));
          sent = true;
          return;
        }
        // Signed for the relay with the write key: the relay trims behind it only so.
        const { time, bytes } = snapshotSignedBytes(codec.relayRoom, Date.now(), frame);
        const signature = await codec.signForRelay(bytes);
        if (!signature || this.ws.readyState !== 1) return;
        this.ws.send(signedSnapshotFrame(time, signature, frame));
        sent = true;
      });
      this.out = done.catch(() => undefined);
      await done;
      return sent;
    }
    close(code?: number, reason?: string): void {
      this.ws.close(code, reason);
    }
    /**
     * Seal one message for the wire: to a relay that checks document frames, in a room whose
     * name carries the writer, a document update goes signed for the relay too (relayControl.ts).
     */
    private seal(message: Uint8Array, opts: { hello?: boolean; audience?: boolean } = {}) {
      const checked =
        this.relayLevel >= RELAY_LEVEL_SIGNED_UPDATES &&
        namesWriter &&
        kindOf(message) === FRAME_KINDS.syncUpdate;
      return checked ? codec.sealForRelay(message, opts) : codec.seal(message, opts);
    }
    /**
     * Whether this member is a viewer of a large room now (its presence goes as audience
     * presence); tells a relay that understands it whether to send it the others' (it does not
     * open them).
     */
    private syncAudience(): boolean {
      const audience = hooks.audience?.() ?? false;
      if (
        this.relayLevel >= RELAY_LEVEL_SNAPSHOTS &&
        this.ws.readyState === 1 &&
        audience === this.takesAudience
      ) {
        this.takesAudience = !audience;
        this.ws.send(audienceFrame(this.takesAudience));
      }
      return audience;
    }
    private receive(data: unknown): void {
      const bytes = toBytes(data);
      hooks.alive();
      if (!bytes || bytes.length === 0) return hooks.refused('not a binary frame');
      if (bytes[0] === CONTROL_VERSION_BYTE) {
        if (bytes[1] === CONTROL_MEMBERS && bytes.length >= 4) {
          hooks.members(bytes[2]! | (bytes[3]! << 8));
          this.syncAudience();
        } else if (bytes[1] === CONTROL_LOG && bytes.length >= 6) {
          // In order with the frames before it: the catch-up it follows is applied first.
          const n = new DataView(bytes.buffer, bytes.byteOffset).getUint32(2, true);
          this.inq = this.inq.then(() => hooks.log?.(n, this));
        }
        return;
      }
      // Another viewer's presence, to a viewer of a large room: not opened (that is the point).
      if (bytes[1] === FRAME_KINDS.audience && hooks.audience?.()) return;
      const copy = bytes.slice();
      // Study frames in their own order: the session's never wait behind chunk pieces.
      if (copy[1] === FRAME_KINDS.study) {
        this.studyq = this.studyq
          .then(() => codec.open(copy))
          .then((opened) => {
            if (!opened.ok) return hooks.refused(opened.error);
            if (opened.kind === FRAME_KINDS.study) hooks.study?.(opened.message);
          })
          .catch((e: Error) => hooks.refused(`frame handling failed (${e.message})`));
        return;
      }
      this.inq = this.inq
        .then(() => codec.open(copy))
        .then((opened) => {
          if (!opened.ok) return hooks.refused(opened.error);
          const m = opened.message;
          if (opened.kind === FRAME_KINDS.study) return hooks.refused('study frame out of order');
          this.onmessage?.({ data: m.buffer.slice(m.byteOffset, m.byteOffset + m.byteLength) });
          if (opened.hello && opened.kind === FRAME_KINDS.syncRequest) hooks.hello(this);
        })
        .catch((e: Error) => hooks.refused(`frame handling failed (${e.message})`));
    }
  };
}
