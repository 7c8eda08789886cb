/**
 * The y-websocket relay, for peers that cannot connect directly (a hospital firewall without
 * UDP): ws://host:port/relay/<room> speaks y-websocket's protocol (sync step 1/2, update,
 * awareness, awareness query). The room's document lives in memory only while someone is
 * connected — never on disk, never in a log — so a late joiner behind the firewall still gets
 * the full state from whoever is online.
 *
 * No trust in clients: frame cap, token bucket, a cap on rooms, on connections per room and on
 * the document size; every update is decoded (structure checked) before it is applied; a frame
 * that does not parse closes that connection and nothing else.
 */
import type { IncomingMessage } from 'node:http';
import type { Duplex } from 'node:stream';
import { WebSocketServer, type RawData, type WebSocket } from 'ws';
import * as Y from 'yjs';
import * as decoding from 'lib0/decoding';
import * as encoding from 'lib0/encoding';
import {
  Awareness,
  applyAwarenessUpdate,
  encodeAwarenessUpdate,
  removeAwarenessStates,
} from 'y-protocols/awareness';
import { MAX_UPDATE_BYTES, ROOM_ID_CHARS } from '../app/shared/limits.ts';
import { tryApplyUpdate } from '../app/shared/scene/remote.ts';
import { createTokenBucket } from '../app/shared/tokenBucket.ts';

export interface RelayOptions {
  maxMessageBytes: number;
  messagesPerSecond: number;
  burst: number;
  maxRooms: number;
  maxConnectionsPerRoom: number;
  maxDocumentBytes: number;
  reason: (why: string) => void;
}

export const DEFAULT_RELAY: RelayOptions = {
  maxMessageBytes: MAX_UPDATE_BYTES,
  messagesPerSecond: 400,
  burst: 800,
  maxRooms: 500,
  maxConnectionsPerRoom: 64,
  maxDocumentBytes: 16 * 1024 * 1024,
  reason: () => undefined,
};

const SYNC = 0,
  AWARENESS = 1,
  QUERY_AWARENESS = 3;
const STEP1 = 0,
  STEP2 = 1,
  UPDATE = 2;
export const RELAY_PATH = new RegExp(`^/relay/(${ROOM_ID_CHARS})$`);

interface Room {
  doc: Y.Doc;
  awareness: Awareness;
  conns: Map<WebSocket, Set<number>>;
  bytes: number;
}

export interface Relay {
  handleUpgrade(req: IncomingMessage, socket: Duplex, head: Buffer): void;
  stats(): { rooms: number; connections: number };
  close(): void;
}

export function createRelay(options: Partial<RelayOptions> = {}): Relay {
  const o = { ...DEFAULT_RELAY, ...options };
  const rooms = new Map<string, Room>();
  const wss = new WebSocketServer({
    noServer: true,
    maxPayload: o.maxMessageBytes,
    perMessageDeflate: false,
  });

  const send = (ws: WebSocket, bytes: Uint8Array) => {
    if (ws.readyState === ws.OPEN) ws.send(bytes, (err) => err && ws.terminate());
  };
  const frame = (type: number, write: (e: encoding.Encoder) => void) => {
    const e = encoding.createEncoder();
    encoding.writeVarUint(e, type);
    write(e);
    return encoding.toUint8Array(e);
  };

  function room(name: string): Room | null {
    const existing = rooms.get(name);
    if (existing) return existing;
    if (rooms.size >= o.maxRooms) return null;
    const doc = new Y.Doc();
    const awareness = new Awareness(doc);
    awareness.setLocalState(null); // the relay is not a participant
    const r: Room = { doc, awareness, conns: new Map(), bytes: 0 };
    doc.on('update', (update: Uint8Array, origin: unknown) => {
      r.bytes += update.length;
      const msg = frame(SYNC, (e) => {
        encoding.writeVarUint(e, UPDATE);
        encoding.writeVarUint8Array(e, update);
      });
      for (const ws of r.conns.keys()) if (ws !== origin) send(ws, msg);
    });
    awareness.on(
      'update',
      ({ added, updated, removed }: Record<string, number[]>, origin: unknown) => {
        const changed = [...added!, ...updated!, ...removed!];
        const owner = r.conns.get(origin as WebSocket);
        if (owner) {
          for (const id of added!) owner.add(id);
          for (const id of removed!) owner.delete(id);
        }
        const msg = frame(AWARENESS, (e) =>
          encoding.writeVarUint8Array(e, encodeAwarenessUpdate(awareness, changed)),
        );
        for (const ws of r.conns.keys()) if (ws !== origin) send(ws, msg);
      },
    );
    rooms.set(name, r);
    return r;
  }

  function leave(name: string, r: Room, ws: WebSocket) {
    const ids = r.conns.get(ws);
    r.conns.delete(ws);
    if (ids && ids.size) removeAwarenessStates(r.awareness, [...ids], null);
    if (r.conns.size === 0) {
      r.awareness.destroy();
      r.doc.destroy();
      rooms.delete(name);
    }
  }

  function onConnection(ws: WebSocket, name: string) {
    const r = room(name);
    if (!r) return ws.close(1013, 'relay busy');
    if (r.conns.size >= o.maxConnectionsPerRoom) return ws.close(1013, 'room full');
    r.conns.set(ws, new Set());
    const bucket = createTokenBucket(o.messagesPerSecond, o.burst);
    const drop = (code: number, why: string) => {
      o.reason(`relay: ${why}`);
      ws.close(code, why);
      setTimeout(() => ws.terminate(), 1000).unref();
    };
    ws.on('error', () => undefined);
    ws.on('close', () => leave(name, r, ws));
    ws.on('message', (data: RawData, isBinary: boolean) => {
      if (!bucket.take()) return drop(1008, 'rate limit');
      if (!isBinary) return drop(1008, 'text frame');
      const bytes = new Uint8Array(data as Buffer);
      try {
        const d = decoding.createDecoder(bytes);
        const type = decoding.readVarUint(d);
        if (type === SYNC) {
          const step = decoding.readVarUint(d);
          const payload = decoding.readVarUint8Array(d);
          if (step === STEP1) {
            const diff = Y.encodeStateAsUpdate(r.doc, payload);
            send(
              ws,
              frame(SYNC, (e) => {
                encoding.writeVarUint(e, STEP2);
                encoding.writeVarUint8Array(e, diff);
              }),
            );
          } else if (step === STEP2 || step === UPDATE) {
            if (r.bytes + payload.length > o.maxDocumentBytes)
              return drop(1009, 'document over the relay cap');
            // Decoded whole before anything is applied: a malformed update is rejected.
            if (!tryApplyUpdate(r.doc, payload, ws, o.maxMessageBytes).ok)
              return drop(1008, 'malformed update');
          } else return drop(1008, 'unknown sync step');
        } else if (type === AWARENESS) {
          applyAwarenessUpdate(r.awareness, decoding.readVarUint8Array(d), ws);
        } else if (type === QUERY_AWARENESS) {
          send(
            ws,
            frame(AWARENESS, (e) =>
              encoding.writeVarUint8Array(
                e,
                encodeAwarenessUpdate(r.awareness, [...r.awareness.getStates().keys()]),
              ),
            ),
          );
        } else return drop(1008, 'unknown message type');
      } catch {
        return drop(1008, 'unparsable frame');
      }
    });
    // Greet as the y-websocket server does: our state vector, then who is here.
    send(
      ws,
      frame(SYNC, (e) => {
        encoding.writeVarUint(e, STEP1);
        encoding.writeVarUint8Array(e, Y.encodeStateVector(r.doc));
      }),
    );
    const present = [...r.awareness.getStates().keys()];
    if (present.length)
      send(
        ws,
        frame(AWARENESS, (e) =>
          encoding.writeVarUint8Array(e, encodeAwarenessUpdate(r.awareness, present)),
        ),
      );
  }

  return {
    handleUpgrade(req, socket, head) {
      const m = RELAY_PATH.exec(new URL(req.url ?? '/', 'http://x').pathname);
      if (!m) return void socket.destroy();
      wss.handleUpgrade(req, socket, head, (ws) => onConnection(ws, m[1]!));
    },
    stats: () => ({
      rooms: rooms.size,
      connections: [...rooms.values()].reduce((n, r) => n + r.conns.size, 0),
    }),
    close() {
      for (const r of rooms.values()) for (const ws of r.conns.keys()) ws.terminate();
      wss.close();
    },
  };
}
