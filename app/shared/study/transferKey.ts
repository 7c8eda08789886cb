/**
 * A window's transfer key: an Ed25519 key pair made for the window (WebCrypto, not extractable),
 * whose raw public key, in base64url, is the window's transfer tag. Every study message the
 * window sends is signed by it (transferProtocol.ts, the wire format), and a message is acted on
 * only when its signature verifies for the tag in its `from` — so a member of the room (a viewer
 * link holder too: the room's seal is everyone's) cannot speak in another window's tag, and a
 * provider is dropped only for what it signed itself (issue 33, item 6).
 *
 * Why a signature per message, pieces included, and not a MAC: on the relay every member reads
 * every message, so a MAC key would have to be agreed (X25519) per pair first; an Ed25519
 * signature needs no handshake and no state. It costs two SHA-512 passes to sign a 60 KB piece
 * and one to verify it: about 0.6 ms each on the 2-core CI machine (Node 20), some 10 ms of CPU
 * per MB at each end, the same order as the SHA-256 the fetcher already takes of every chunk.
 * Pure.
 */
import { concat, fromB64url, toB64url, utf8, type Bytes } from '../trust/bytes.ts';
import { importVerifyKey, signBytes, verifyBytes } from '../trust/keys.ts';
import {
  encodeTransfer,
  TRANSFER_SIGN_LABEL,
  type ReceivedTransfer,
  type TransferLink,
  type TransferMessage,
  type TransferSpeaker,
  type UnsentTransfer,
} from './transferProtocol.ts';

type Key = Awaited<ReturnType<typeof globalThis.crypto.subtle.importKey>>;
const LABEL = utf8(TRANSFER_SIGN_LABEL);
/** Verify keys kept (one per peer tag seen): a flood of new tags evicts the oldest. */
const MAX_KEYS = 256;

/** This window's side of the key: its tag and a signer. */
export interface TransferKey {
  readonly tag: string;
  sign(body: Uint8Array): Promise<Bytes>;
}

/** A fresh key for this window (the private half never leaves WebCrypto). */
export async function createTransferKey(): Promise<TransferKey> {
  const subtle = globalThis.crypto.subtle;
  const pair = (await subtle.generateKey({ name: 'Ed25519' }, false, ['sign', 'verify'])) as {
    privateKey: Key;
    publicKey: Key;
  };
  const tag = toB64url(new Uint8Array(await subtle.exportKey('raw', pair.publicKey)));
  return { tag, sign: (body) => signBytes(pair.privateKey, concat(LABEL, body)) };
}

/** The message on the wire, in `key`'s tag: body · signature. */
export async function signTransfer(key: TransferKey, m: UnsentTransfer): Promise<Bytes> {
  const body = encodeTransfer({ ...m, from: key.tag } as TransferMessage);
  return concat(body, await key.sign(body));
}

/** Sends messages signed by this window's key (which may still be in the making). */
export function createSpeaker(key: Promise<TransferKey>): TransferSpeaker {
  const send = async (link: TransferLink, m: UnsentTransfer) =>
    link.send(await signTransfer(await key, m));
  return { send, say: (link, m) => send(link, m).catch(() => undefined) };
}

/** Checks messages against the tags they claim; keeps the peers' imported keys. */
export function createTransferVerifier(): { verify(r: ReceivedTransfer): Promise<boolean> } {
  const keys = new Map<string, Promise<Key | null>>();
  function keyOf(tag: string): Promise<Key | null> {
    let k = keys.get(tag);
    if (!k) {
      // The tag's format is checked at decoding; a point that is not a key fails here.
      k = Promise.resolve()
        .then(() => importVerifyKey(fromB64url(tag)))
        .catch(() => null);
      keys.set(tag, k);
      if (keys.size > MAX_KEYS) keys.delete(keys.keys().next().value!);
    }
    return k;
  }
  return {
    async verify({ m, body, signature }) {
      const key = await keyOf(m.from);
      return key !== null && verifyBytes(key, signature, concat(LABEL, body));
    },
  };
}
