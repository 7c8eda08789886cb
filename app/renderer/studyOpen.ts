/**
 * Which study the page opens: `?study=<url>` (default: the demo phantom served at ./study/), or
 * `?study=local:`, the folder last picked or imported (kept in IndexedDB).
 */
import { openStudy, type Study } from '../shared/study/reader.ts';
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
