/**
 * A streaming reader of `multipart/related` bodies (RFC 2387 over RFC 2046's framing), for
 * WADO-RS retrieves: parts are handed on as their bytes arrive, so a series of hundreds of MB
 * is written to disk as it comes and never held whole. A body that ends before its closing
 * delimiter, a part shorter or longer than its Content-Length, and a part's headers past
 * 16 KiB are refused by name — a truncated answer is never taken for a complete one.
 *
 * Why not dicomweb-client's parser: that library runs on XMLHttpRequest (absent from Node 20)
 * and parses a whole response held in memory; see dicomweb.ts.
 */

export interface PartSink {
  /** A part starts; its headers, names lower-cased. */
  begin(headers: Map<string, string>, index: number): void | Promise<void>;
  data(bytes: Uint8Array): void | Promise<void>;
  end(): void | Promise<void>;
}

/** What is wrong with a multipart body (the caller adds the server and the series). */
export class MultipartError extends Error {
  constructor(message: string) {
    super(message);
    this.name = 'MultipartError';
  }
}

const MAX_HEADER_BYTES = 16 * 1024;
const CR = 13;

/** The boundary of a `multipart/…; boundary=…` content type, or null. */
export function boundaryOf(contentType: string): string | null {
  const m = /;\s*boundary=(?:"([^"]{1,70})"|([^\s;"]{1,70}))/i.exec(contentType);
  return m ? (m[1] ?? m[2]!) : null;
}

/** A parameter of a content type (`type`, `transfer-syntax`), lower-cased, unquoted. */
export function contentTypeParam(contentType: string, name: string): string | null {
  const m = new RegExp(`;\\s*${name}=(?:"([^"]*)"|([^\\s;"]*))`, 'i').exec(contentType);
  return m ? (m[1] ?? m[2]!).toLowerCase() : null;
}

function indexOfBytes(hay: Uint8Array, needle: Uint8Array, from: number): number {
  // Scan for the needle's first byte natively (Uint8Array#indexOf), then compare the rest.
  const first = needle[0]!;
  for (let i = hay.indexOf(first, from); i >= 0 && i <= hay.length - needle.length;) {
    let k = 1;
    while (k < needle.length && hay[i + k] === needle[k]) k++;
    if (k === needle.length) return i;
    i = hay.indexOf(first, i + 1);
  }
  return -1;
}

function concat(a: Uint8Array, b: Uint8Array): Uint8Array {
  if (!a.length) return b;
  const out = new Uint8Array(a.length + b.length);
  out.set(a);
  out.set(b, a.length);
  return out;
}

/**
 * Read a multipart body from `chunks`, calling `sink` per part; resolves with the part count.
 * The preamble and the epilogue are skipped; each part's Content-Length, where it has one, is
 * checked against the bytes between its delimiters.
 */
export async function readMultipart(
  chunks: AsyncIterable<Uint8Array>,
  boundary: string,
  sink: PartSink,
): Promise<number> {
  const enc = new TextEncoder();
  // The delimiter is CRLF "--" boundary; a leading CRLF is supplied so a body that opens with
  // the first delimiter (no preamble) is matched the same way.
  const delim = enc.encode(`\r\n--${boundary}`);
  let buf: Uint8Array = Uint8Array.of(CR, 10);
  type State = 'preamble' | 'after' | 'headers' | 'body' | 'done';
  // Widened: the closure below moves it on, which narrowing here cannot see.
  let state = 'preamble' as State;
  let parts = 0;
  let partBytes = 0;
  let declared: number | null = null;

  const endPart = async () => {
    if (declared !== null && partBytes !== declared)
      throw new MultipartError(
        `part ${parts} holds ${partBytes} bytes, its Content-Length says ${declared}`,
      );
    await sink.end();
  };

  const step = async (): Promise<boolean> => {
    switch (state) {
      case 'preamble':
      case 'body': {
        const at = indexOfBytes(buf, delim, 0);
        if (at < 0) {
          // Hand on all but what could be the start of a delimiter split across chunks.
          const keep = Math.min(buf.length, delim.length - 1);
          const out = buf.subarray(0, buf.length - keep);
          if (state === 'body' && out.length) {
            partBytes += out.length;
            await sink.data(out);
          }
          buf = buf.slice(buf.length - keep);
          return false;
        }
        if (state === 'body') {
          if (at) {
            partBytes += at;
            await sink.data(buf.subarray(0, at));
          }
          await endPart();
        }
        buf = buf.subarray(at + delim.length);
        state = 'after';
        return true;
      }
      case 'after': {
        // "--" closes the body; otherwise optional transport padding, then CRLF and a part.
        if (buf.length < 2) return false;
        if (buf[0] === 45 && buf[1] === 45) {
          state = 'done';
          return false;
        }
        let i = 0;
        while (i < buf.length && (buf[i] === 32 || buf[i] === 9)) i++;
        if (buf.length - i < 2) return false;
        if (buf[i] !== CR || buf[i + 1] !== 10)
          throw new MultipartError(`no line break after delimiter ${parts + 1}`);
        buf = buf.subarray(i + 2);
        state = 'headers';
        return true;
      }
      case 'headers': {
        const end = indexOfBytes(buf, enc.encode('\r\n\r\n'), 0);
        // A part without headers opens with a blank line at once.
        const bare = buf.length >= 2 && buf[0] === CR && buf[1] === 10;
        if (end < 0 && !bare) {
          if (buf.length > MAX_HEADER_BYTES)
            throw new MultipartError(`part ${parts + 1}'s headers run past 16 KiB`);
          return false;
        }
        const text = bare ? '' : new TextDecoder('latin1').decode(buf.subarray(0, end));
        const headers = new Map<string, string>();
        for (const line of text.split('\r\n')) {
          const c = line.indexOf(':');
          if (c > 0) headers.set(line.slice(0, c).trim().toLowerCase(), line.slice(c + 1).trim());
        }
        buf = buf.subarray(bare ? 2 : end + 4);
        const len = headers.get('content-length');
        declared = len !== undefined && /^\d+$/.test(len) ? Number(len) : null;
        partBytes = 0;
        await sink.begin(headers, parts++);
        state = 'body';
        return true;
      }
      case 'done':
        return false;
    }
  };

  for await (const chunk of chunks) {
    if (state === 'done') break;
    buf = concat(buf, chunk);
    while (await step());
  }
  while (state !== 'done' && (await step()));
  if (state !== 'done')
    throw new MultipartError(
      state === 'preamble'
        ? 'the body holds no part (no delimiter found)'
        : state === 'body'
          ? `the body ends inside part ${parts} (after ${partBytes + buf.length} of its bytes), before its closing delimiter: a truncated answer`
          : `the body ends after part ${parts} without its closing delimiter: a truncated answer`,
    );
  return parts;
}
