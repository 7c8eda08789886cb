/** Write the phantom study package and its truth file (Node). */
import { writeFile } from 'node:fs/promises';
import { createPhantom, type PhantomOptions } from '../app/shared/phantom/phantom.ts';
import { writeStudy, type WriteProgress } from '../app/shared/study/writer.ts';
import type { Manifest } from '../app/shared/study/schema.ts';
import { dirSink } from './studyFs.ts';
import type { ItkBackend } from './import/io.ts';
import { registerPhantom, type DemoRegistration } from './registerPhantom.ts';

/** The truth file sits beside the package, never inside it: the manifest must not leak it. */
export const truthPathFor = (outDir: string) => `${outDir.replace(/\/+$/, '')}.truth.json`;

export async function writePhantom(
  outDir: string,
  options: Partial<PhantomOptions> = {},
  onProgress?: WriteProgress,
  /** Register the ultrasound as the importer does (the demo): else the package says 'none'. */
  register?: { itk: ItkBackend; log?: (s: string) => void },
): Promise<Manifest & { demoRegistration?: DemoRegistration }> {
  const phantom = createPhantom(options);
  const r = register ? await registerPhantom(phantom, register.itk, register.log) : null;
  const manifest = await writeStudy(
    dirSink(outDir),
    r?.description ?? phantom.description,
    r?.produce ?? phantom.produce,
    onProgress,
  );
  const truth = { ...phantom.truth, ...(r && { demoRegistration: r.score }) };
  await writeFile(truthPathFor(outDir), JSON.stringify(truth, null, 1) + '\n');
  return { ...manifest, ...(r && { demoRegistration: r.score }) };
}
