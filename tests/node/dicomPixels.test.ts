/**
 * Classic DICOM files are read by our own data-set reader (dicomParse.ts: the tags; dicomFrames.ts:
 * the pixels by byte range), not by a GDCM call per file (~60–100 ms each: a 2,000-file cine took
 * minutes). What GDCM (@itk-wasm/image-io) reads from the same files is the reference: the same
 * pixel values, on a real scanner's cine (Sunnybrook, where the shared data is) and on written
 * files in explicit and implicit VR little endian.
 */
import { existsSync, readdirSync } from 'node:fs';
import { join } from 'node:path';
import { readImageNode } from '@itk-wasm/image-io';
import { afterAll, describe, expect, it } from 'vitest';
import { readDicomHeader } from '../../preprocess/import/dicomParse.ts';
import { frameReader } from '../../preprocess/import/dicomFrames.ts';
import { nodeBackend, nodeFile } from '../../preprocess/import/nodeIo.ts';
import { withImplicitVR } from '../support/dicomWriter.ts';
import { tempDir } from '../support/importFixtures.ts';
import { writeTestCine } from '../support/testCine.ts';

const SUNNYBROOK = process.env.SUNNYBROOK_DICOM ?? '../shared/data/sunnybrook/SCD0000101/dicom';
const { dir, remove } = tempDir();
afterAll(remove);

/** The largest difference between our pixels and GDCM's over `paths`. */
async function largestDifference(paths: string[]): Promise<number> {
  let worst = 0;
  for (const path of paths) {
    const gdcm = (await readImageNode(path)).data as ArrayLike<number>;
    const file = await nodeFile(path);
    const ours = await frameReader(file, await readDicomHeader(file), nodeBackend).read(0);
    expect(ours.length, path).toBe(gdcm.length);
    for (let i = 0; i < ours.length; i++)
      worst = Math.max(worst, Math.abs(ours[i]! - Number(gdcm[i])));
  }
  return worst;
}

describe("classic DICOM pixels by our reader are GDCM's", () => {
  it('a real scanner’s cine (Sunnybrook): every 12th file', async (ctx) => {
    if (!existsSync(SUNNYBROOK)) return ctx.skip(`no Sunnybrook data at ${SUNNYBROOK}`);
    const files = readdirSync(SUNNYBROOK)
      .sort()
      .filter((_, i) => i % 12 === 0)
      .map((f) => join(SUNNYBROOK, f));
    expect(files.length).toBeGreaterThan(10);
    expect(await largestDifference(files)).toBe(0);
  }, 120_000);

  it('written files, explicit and implicit VR little endian', async () => {
    const cine = (name: string) =>
      writeTestCine(join(dir, name), {
        slices: 2,
        phases: 2,
        rows: 12,
        columns: 16,
        pixelSpacing: [1.25, 1.5],
        position: (z) => [0, 0, 7 * z],
      });
    const explicit = cine('explicit');
    let implicit: string[] = [];
    withImplicitVR(true, () => void (implicit = cine('implicit')));
    expect(await largestDifference([...explicit, ...implicit])).toBe(0);
  });
});
