/** Write the phantom study package and its truth file (Node). */
import { writeFile } from 'node:fs/promises';
import { createPhantom, type PhantomOptions } from '../app/shared/phantom/phantom.ts';
import { writeStudy, type WriteProgress } from '../app/shared/study/writer.ts';
import type { Manifest } from '../app/shared/study/schema.ts';
import { dirSink } from './studyFs.ts';

/** The truth file sits beside the package, never inside it: the manifest must not leak it. */
export const truthPathFor = (outDir: string) => `${outDir.replace(/\/+$/, '')}.truth.json`;

export async function writePhantom(
  outDir: string,
  options: Partial<PhantomOptions> = {},
  onProgress?: WriteProgress,
): Promise<Manifest> {
  const phantom = createPhantom(options);
  const manifest = await writeStudy(
    dirSink(outDir),
    phantom.description,
    phantom.produce,
    onProgress,
  );
  await writeFile(truthPathFor(outDir), JSON.stringify(phantom.truth, null, 1) + '\n');
  return manifest;
}
