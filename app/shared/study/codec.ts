/**
 * Chunk codec: gzip through the platform's CompressionStream / DecompressionStream (native in
 * Chromium, Electron, workers and Node ≥ 18), so the same code runs everywhere without a JS
 * inflater. Decompression is bounded: it writes into a buffer of the declared size and fails
 * the moment the stream would overflow it, so a hostile chunk cannot make us allocate more.
 */
export type ChunkEncoding = 'gzip';

export async function gzip(data: Uint8Array): Promise<Uint8Array> {
  const stream = new Blob([data as Uint8Array<ArrayBuffer>])
    .stream()
    .pipeThrough(new CompressionStream('gzip'));
  return new Uint8Array(await new Response(stream).arrayBuffer());
}

export class DecodeError extends Error {}

/** Inflate `data` into exactly `expectedBytes` bytes, or throw a DecodeError saying why not. */
export async function gunzipExact(data: Uint8Array, expectedBytes: number): Promise<Uint8Array> {
  const out = new Uint8Array(expectedBytes);
  let written = 0;
  const stream = new Blob([data as Uint8Array<ArrayBuffer>])
    .stream()
    .pipeThrough(new DecompressionStream('gzip'));
  const reader = stream.getReader();
  try {
    for (;;) {
      const { value, done } = await reader.read();
      if (done) break;
      if (written + value.length > expectedBytes) {
        throw new DecodeError(`decompresses to more than the declared ${expectedBytes} bytes`);
      }
      out.set(value, written);
      written += value.length;
    }
  } catch (e) {
    void reader.cancel().catch(() => undefined);
    if (e instanceof DecodeError) throw e;
    throw new DecodeError(`is not valid gzip data (${(e as Error).message})`);
  }
  if (written !== expectedBytes) {
    throw new DecodeError(
      `decompresses to ${written} bytes, the manifest declares ${expectedBytes}`,
    );
  }
  return out;
}
