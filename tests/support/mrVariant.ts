/**
 * A phantom study without its ultrasound, for the browser tests that need a small or unusual MR
 * study: `mrPhases` phases, on `mrGrid` (default the phantom's), with `channels` (default every
 * MR-grid channel), the voxels from `produce` (default the phantom's).
 */
import { join } from 'node:path';
import { createPhantom } from '../../app/shared/phantom/phantom.ts';
import { openStudy, type Study } from '../../app/shared/study/reader.ts';
import type { Grid } from '../../app/shared/study/schema.ts';
import { writeStudy, type ChunkProducer } from '../../app/shared/study/writer.ts';
import { dirSink, dirSource } from '../../preprocess/studyFs.ts';

export async function writeMrVariant(
  root: string,
  name: string,
  opts: { mrPhases: number; mrGrid?: Grid; channels?: string[]; produce?: ChunkProducer },
): Promise<Study> {
  const ph = createPhantom({ mrPhases: opts.mrPhases, usPhases: 1, mrGrid: opts.mrGrid });
  const keep = (id: string) => (opts.channels ? opts.channels.includes(id) : id !== 'us');
  const desc = {
    ...ph.description,
    channels: ph.description.channels.filter((c) => keep(c.id)),
    modalities: { mr: ph.description.modalities.mr! },
    grids: { mr: ph.description.grids.mr! },
  };
  delete (desc as { registration?: unknown }).registration;
  await writeStudy(dirSink(join(root, name)), desc, opts.produce ?? ph.produce);
  return openStudy(dirSource(join(root, name)));
}
