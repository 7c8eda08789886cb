/**
 * A package's masks against the masks a BINARY SEG was made of (preprocess/export/segDocument.ts
 * writes a u8 soft mask's voxel ≥ 128 as inside): for the tests that import an exported SEG
 * back, by `--labels`, from a PACS in Node, or in the app's Open from PACS.
 */
import { MASK_CHANNELS } from '../../app/shared/schema/channels.ts';
import type { Study } from '../../app/shared/study/reader.ts';
import { MASK_THRESHOLD_U8 } from '../../preprocess/export/segDocument.ts';

/** Per `channel/phase` (1-based), the voxels where `got`'s mask and `want`'s differ at 50 %. */
export async function wrongAt50(got: Study, want: Study): Promise<Record<string, number>> {
  const wrong: Record<string, number> = {};
  const phases = want.manifest.modalities.mr!.phaseTimes.length;
  const inside = (v: number) => +(v >= MASK_THRESHOLD_U8);
  for (const c of MASK_CHANNELS)
    for (let p = 0; p < phases; p++) {
      const [a, b] = [await got.loadChunk(c.id, p), await want.loadChunk(c.id, p)];
      let n = a.length === b.length ? 0 : Math.max(a.length, b.length); // another grid: all
      a.forEach((v, i) => {
        if (inside(v) !== inside(b[i]!)) n++;
      });
      wrong[`${c.id}/${p + 1}`] = n;
    }
  return wrong;
}

/** Whether `wrongAt50` found no voxel wrong anywhere. */
export const allZero = (wrong: Record<string, number>) =>
  Object.values(wrong).every((n) => n === 0);
