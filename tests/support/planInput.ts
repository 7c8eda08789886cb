/**
 * A plan report's input made in Node, for the export's tests: the planner run on a study's own
 * texels (app/shared/plan, the code the page's plan worker runs), the suggested device placed
 * in the defect and following it (the report CLI's default), the author as the report lists
 * them first; no views, no comments. And a small PDF of our own, of odd length.
 */
import { packMrGrid } from '../../app/shared/render/cpuRaycast.ts';
import { measureShapes, planCycle, type CyclePlan } from '../../app/shared/plan/cycle.ts';
import { checkFit } from '../../app/shared/plan/fit.ts';
import type { ReportInput } from '../../app/shared/plan/report.ts';
import { studyRimLandmarks } from '../../app/shared/plan/rims.ts';
import { sizeForWaist, suggestSize } from '../../app/shared/occluder/catalogue.ts';
import type { Study } from '../../app/shared/study/reader.ts';

const plans = new Map<string, Promise<CyclePlan>>();

/** The study's plan (measured once per package content: identical chunks, identical plan). */
function planOf(study: Study): Promise<CyclePlan> {
  const key = study.manifest.chunks.map((c) => c.sha256).join();
  let p = plans.get(key);
  if (!p) {
    p = (async () => {
      const m = study.manifest;
      const mr = m.modalities.mr!;
      const grid = m.grids[mr.grid]!;
      const texels: Uint8Array[] = [];
      for (let k = 0; k < mr.phaseTimes.length; k++) {
        const ch: Record<string, Uint8Array> = {};
        for (const id of ['mr', 'laa', 'myo', 'rav']) ch[id] = await study.loadChunk(id, k);
        texels.push(packMrGrid(ch));
      }
      const cache = measureShapes((k) => texels[k]!, grid, texels.length);
      return planCycle((k) => texels[k]!, grid, cache, studyRimLandmarks(m.landmarks), {});
    })();
    plans.set(key, p);
  }
  return p;
}

export async function planReportInput(study: Study, author: string): Promise<ReportInput> {
  const plan = await planOf(study);
  if (!plan.largest || !plan.track) throw new Error('the study has no measured defect');
  const size = suggestSize(plan.largest.maxDiameterMm) ?? sizeForWaist(plan.largest.maxDiameterMm);
  const fit = checkFit(plan, size.waistDiameterMm, () => [0, 0, 0]);
  const ed = plan.track[0]!;
  const m = study.manifest;
  return {
    generatedAt: new Date().toISOString(),
    app: 'Atrium',
    study: {
      label: m.label ?? 'study',
      checksum: study.identity.id,
      mrPhases: m.modalities.mr!.phaseTimes.length,
      phaseTimes: m.modalities.mr!.phaseTimes,
      heartRateBpm: m.heartRateBpm,
    },
    participants: [
      { name: author, role: "editor (this report's author)", fingerprint: '1f2e 3d4c 5b6a 7980' },
      { name: 'Grace Hopper', role: 'present', fingerprint: null },
    ],
    device: {
      model: size.model ?? `${size.waistDiameterMm} mm (between catalogue sizes)`,
      waistMm: size.waistDiameterMm,
      laDiscMm: size.laDiscDiameterMm,
      raDiscMm: size.raDiscDiameterMm,
      frame: 'septum',
      positionMm: ed.center,
      axis: ed.normal,
      offsetMm: [0, 0, 0],
      cableAttached: true,
      visible: true,
    },
    plan,
    fit,
    endDiastole: 0,
    endSystole: 0,
    views: [],
    comments: [],
  };
}

/** A one-page PDF, valid enough for a viewer, of odd length. */
export function tinyPdf(): Uint8Array {
  const text = [
    '%PDF-1.4',
    '1 0 obj <</Type/Catalog/Pages 2 0 R>> endobj',
    '2 0 obj <</Type/Pages/Kids[3 0 R]/Count 1>> endobj',
    '3 0 obj <</Type/Page/Parent 2 0 R/MediaBox[0 0 595 842]>> endobj',
    'trailer <</Root 1 0 R>>',
    '%%EOF',
  ].join('\n');
  return new TextEncoder().encode(text.length % 2 ? text : `${text} `);
}
