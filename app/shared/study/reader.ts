import { DecodeError, gunzipExact } from './codec.ts';
import { TooLargeError, type StudySource } from './io.ts';
import {
  MANIFEST_FILE,
  MAX_MANIFEST_BYTES,
  parseManifest,
  StudyError,
  type ChunkEntry,
  type Manifest,
} from './schema.ts';
import type { StudyIdentity } from './identity.ts';
import { sha256Hex } from './sha256.ts';

export interface Study {
  readonly manifest: Manifest;
  readonly location: string;
  /** sha256 of the manifest's bytes and the package's size: what invites name. */
  readonly identity: StudyIdentity;
  /**
   * A package file's bytes as stored (the manifest, or a chunk's gzip), for serving the study to
   * peers; chunk files are checked against the manifest first.
   */
  readFile(path: string): Promise<Uint8Array>;
  /** The verified, decompressed uint8 voxels of one (channel, phase). */
  loadChunk(channel: string, phase: number): Promise<Uint8Array>;
  /**
   * One (channel, phase)'s manifest entry and its bytes as stored, size-checked but not yet
   * verified: `decodeChunk` (which a worker may run) checks and inflates them.
   */
  readChunk(channel: string, phase: number): Promise<{ entry: ChunkEntry; packed: Uint8Array }>;
  /** Chunks in package order (phase 0 first), for progressive loading. */
  readonly order: readonly ChunkEntry[];
}

async function readChecked(
  source: StudySource,
  path: string,
  maxBytes: number,
): Promise<Uint8Array> {
  try {
    return await source.read(path, maxBytes);
  } catch (e) {
    if (e instanceof TooLargeError)
      throw new StudyError(path, `is larger than the ${maxBytes} bytes allowed`);
    throw new StudyError(path, `cannot be read (${(e as Error).message})`);
  }
}

/** Open and validate a study package. Rejects with a StudyError naming the file and the problem. */
export async function openStudy(source: StudySource): Promise<Study> {
  const bytes = await readChecked(source, MANIFEST_FILE, MAX_MANIFEST_BYTES);
  let json: unknown;
  try {
    json = JSON.parse(new TextDecoder('utf-8', { fatal: true }).decode(bytes));
  } catch (e) {
    throw new StudyError(MANIFEST_FILE, `is not valid JSON (${(e as Error).message})`);
  }
  const manifest = parseManifest(json, MANIFEST_FILE);
  const index = new Map(manifest.chunks.map((c) => [`${c.channel}/${c.phase}`, c]));
  const byFile = new Map(manifest.chunks.map((c) => [c.file, c]));
  const identity: StudyIdentity = {
    id: await sha256Hex(bytes),
    bytes: manifest.chunks.reduce((n, c) => n + c.bytes, bytes.length),
  };

  async function storedChunk(entry: ChunkEntry): Promise<Uint8Array> {
    const packed = await readChecked(source, entry.file, entry.bytes);
    if (packed.length !== entry.bytes)
      throw new StudyError(
        entry.file,
        `is ${packed.length} bytes, the manifest declares ${entry.bytes}`,
      );
    return packed;
  }
  const packedChunk = async (entry: ChunkEntry) => {
    const packed = await storedChunk(entry);
    await verifyChunk(entry, packed);
    return packed;
  };
  function entryOf(channel: string, phase: number): ChunkEntry {
    const entry = index.get(`${channel}/${phase}`);
    if (!entry) throw new StudyError(MANIFEST_FILE, `has no chunk ${channel}/${phase}`);
    return entry;
  }
  async function readChunk(channel: string, phase: number) {
    const entry = entryOf(channel, phase);
    return { entry, packed: await storedChunk(entry) };
  }
  async function loadChunk(channel: string, phase: number): Promise<Uint8Array> {
    const { entry, packed } = await readChunk(channel, phase);
    return decodeChunk(entry, packed);
  }
  async function readFile(path: string): Promise<Uint8Array> {
    if (path === MANIFEST_FILE) return bytes;
    const entry = byFile.get(path);
    if (!entry) throw new StudyError(path, 'is not a file of this package');
    return packedChunk(entry);
  }
  return {
    manifest,
    location: source.location,
    identity,
    readFile,
    loadChunk,
    readChunk,
    order: manifest.chunks,
  };
}

/** Check a stored chunk against its manifest entry's sha256; a StudyError names the file. */
export async function verifyChunk(entry: ChunkEntry, packed: Uint8Array): Promise<void> {
  const digest = await sha256Hex(packed);
  if (digest !== entry.sha256)
    throw new StudyError(
      entry.file,
      `checksum mismatch (sha256 ${digest.slice(0, 12)}…, manifest ${entry.sha256.slice(0, 12)}…)`,
    );
}

/** Verify and inflate one stored chunk to exactly its declared voxels (pure: runs in a worker). */
export async function decodeChunk(entry: ChunkEntry, packed: Uint8Array): Promise<Uint8Array> {
  await verifyChunk(entry, packed);
  try {
    return await gunzipExact(packed, entry.rawBytes);
  } catch (e) {
    if (e instanceof DecodeError) throw new StudyError(entry.file, e.message);
    throw e;
  }
}

/** Verify every chunk (and, where the source lists files, that no unlisted file is present). */
export async function verifyStudy(
  source: StudySource,
  onChunk?: (i: number, n: number) => void,
): Promise<Manifest> {
  const study = await openStudy(source);
  if (source.list) {
    const listed = new Set([MANIFEST_FILE, ...study.manifest.chunks.map((c) => c.file)]);
    for (const f of await source.list())
      if (!listed.has(f))
        throw new StudyError(f, 'is an extra file that the manifest does not list');
  }
  let i = 0;
  for (const c of study.order) {
    await study.loadChunk(c.channel, c.phase);
    onChunk?.(++i, study.order.length);
  }
  return study.manifest;
}
