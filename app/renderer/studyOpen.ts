/**
 * Which study the page opens: `?study=<url>` (default: the demo phantom served at ./study/), or
 * `?study=local:`, the folder last picked or imported (kept in IndexedDB).
 */
import { axisToQuaternion } from '../shared/occluder/pose.ts';
import type { V3 } from '../shared/occluder/sdf.ts';
import { gridBounds } from '../shared/render/volumeGeometry.ts';
import { HEART_RATE_BPM } from '../shared/scene/fields.ts';
import { defaultScene, type SceneState } from '../shared/scene/sceneDoc.ts';
import { openStudy, type Study } from '../shared/study/reader.ts';
import type { StudyTiming } from './scene/sceneProjection.ts';
import { fetchSource } from './fetchSource.ts';
import { filesSource, loadPicked, LOCAL_STUDY } from './folderSource.ts';

export const DEMO_STUDY = './study/';

/** What the Study section shows for a URL: the demo, or the study folder's name. */
export const studyLabel = (url: string) =>
  url === DEMO_STUDY
    ? 'Demo phantom'
    : decodeURIComponent(url.replace(/\/+$/, '').split('/').pop() ?? url);

export async function openPageStudy(
  studyUrl: string,
): Promise<{ study: Study; label: string; shown: string }> {
  if (studyUrl !== LOCAL_STUDY) {
    const study = await openStudy(fetchSource(studyUrl));
    return { study, label: studyLabel(studyUrl), shown: studyLabel(studyUrl) };
  }
  const picked = await loadPicked();
  if (!picked) throw new Error('the picked folder is gone');
  const study = await openStudy(filesSource(picked));
  return { study, label: picked.label, shown: `Folder: ${picked.label}` };
}

/** What the page takes from an open study: its timing, the device's home, the scene's base. */
export function studyScene(study: Study): {
  timing: StudyTiming;
  mrDims: readonly number[];
  home: () => { position: V3; axis: V3 };
  base: SceneState;
} {
  const m = study.manifest;
  const mrGrid = m.grids[m.modalities.mr!.grid]!;
  const hasUs = !!m.modalities.us && m.channels.some((c) => c.id === 'us');
  // The device starts at the centre of the MR volume, its axis along +x (patient left: roughly
  // right atrium → left atrium); the user moves it onto the defect.
  const home = () => ({ position: gridBounds(mrGrid).center as V3, axis: [1, 0, 0] as V3 });
  /** What the document does not hold yet comes from the study. */
  const base = defaultScene();
  base.playback.bpm = Math.min(HEART_RATE_BPM.max, Math.max(HEART_RATE_BPM.min, m.heartRateBpm));
  base.occluder.position = [...home().position];
  base.occluder.rotation = axisToQuaternion(home().axis);
  base.channels.us.visible &&= hasUs;
  return {
    timing: {
      mrTimes: m.modalities.mr!.phaseTimes,
      usTimes: m.modalities.us?.phaseTimes ?? [],
      hasUs,
      minSpacingMm: Math.min(...mrGrid.spacing),
    },
    mrDims: mrGrid.dims,
    home,
    base,
  };
}
