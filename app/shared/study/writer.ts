import { gzip } from './codec.ts';
import type { StudySink } from './io.ts';
import {
  MANIFEST_FILE,
  parseManifest,
  STUDY_FORMAT,
  STUDY_VERSION,
  type ChunkEntry,
  type Manifest,
} from './schema.ts';
import { sha256Hex } from './sha256.ts';

/** Everything of a manifest except the chunk table, which the writer fills in. */
export type StudyDescription = Omit<Manifest, 'format' | 'version' | 'chunks'>;

/** Produces the uint8 voxels of one (channel, phase), on demand so a writer holds one at a time. */
export type ChunkProducer = (channel: string, phase: number) => Uint8Array | Promise<Uint8Array>;

export interface WriteProgress {
  (done: number, total: number, chunk: { channel: string; phase: number }): void;
}

/**
 * Write a study package: chunks in phase-major order (phase 0 first), then the manifest, then
 * commit. The manifest is validated by the same parser the reader uses before anything commits.
 */
export async function writeStudy(
  sink: StudySink,
  desc: StudyDescription,
  produce: ChunkProducer,
  onProgress?: WriteProgress,
): Promise<Manifest> {
  try {
    const phaseCount = (ch: { modality: 'mr' | 'us' }) =>
      desc.modalities[ch.modality]?.phaseTimes.length ?? 0;
    const maxPhases = Math.max(...desc.channels.map(phaseCount));
    const total = desc.channels.reduce((s, ch) => s + phaseCount(ch), 0);
    const chunks: ChunkEntry[] = [];
    for (let phase = 0; phase < maxPhases; phase++) {
      for (const ch of desc.channels) {
        if (phase >= phaseCount(ch)) continue;
        const grid = desc.grids[desc.modalities[ch.modality]!.grid]!;
        const raw = await produce(ch.id, phase);
        const want = grid.dims[0] * grid.dims[1] * grid.dims[2];
        if (raw.length !== want)
          throw new Error(
            `chunk ${ch.id}/${phase} has ${raw.length} bytes, its grid needs ${want}`,
          );
        const packed = await gzip(raw);
        const file = `chunks/${ch.id}-${String(phase).padStart(3, '0')}.gz`;
        await sink.write(file, packed);
        chunks.push({
          channel: ch.id,
          phase,
          file,
          encoding: 'gzip',
          bytes: packed.length,
          rawBytes: raw.length,
          sha256: await sha256Hex(packed),
        });
        onProgress?.(chunks.length, total, { channel: ch.id, phase });
      }
    }
    const manifest: Manifest = { format: STUDY_FORMAT, version: STUDY_VERSION, ...desc, chunks };
    parseManifest(JSON.parse(JSON.stringify(manifest)));
    await sink.write(
      MANIFEST_FILE,
      new TextEncoder().encode(JSON.stringify(manifest, null, 1) + '\n'),
    );
    await sink.commit();
    return manifest;
  } catch (e) {
    await sink.abort();
    throw e;
  }
}
