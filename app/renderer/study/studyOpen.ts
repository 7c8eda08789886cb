/**
 * Which study the page opens: `?study=<url>` (default: the demo phantom served at ./study/),
 * `?study=local:`, the folder last picked or imported (kept in IndexedDB), or `?study=kept:<id>`,
 * a study fetched from a session's peers earlier. An invite that names its study wins: the page
 * opens that study — the one asked for if it is it, else the kept copy, else (once the user
 * accepts) the one fetched from the session's peers — and never joins a session with another.
 */
import { axisToQuaternion } from '../../shared/occluder/pose.ts';
import type { V3 } from '../../shared/math/vec3.ts';
import { gridBounds } from '../../shared/render/volumeGeometry.ts';
import { HEART_RATE_BPM } from '../../shared/schema/fields.ts';
import { defaultScene, type SceneState } from '../../shared/scene/sceneDoc.ts';
import { openStudy, type Study } from '../../shared/study/reader.ts';
import type { StudyTiming } from '../scene/sceneProjection.ts';
import { fetchSource } from './fetchSource.ts';
import { filesSource, loadPicked, LOCAL_STUDY } from './folderSource.ts';
import type { Invite } from '../../shared/scene/invite.ts';
import type { StudyIdentity } from '../../shared/study/identity.ts';
import { autoMrTable } from '../../shared/render/lut.ts';
import { channelName, mrGridLayout } from '../../shared/schema/channels.ts';
import { primaryImage } from '../../shared/schema/ctValues.ts';
import type { Residency } from '../gpu/residency.ts';
import { KEPT_PREFIX, keptSource, keptStudy } from './studyLibrary.ts';

export const DEMO_STUDY = './study/';

/**
 * What the Study section shows: the manifest's own label where it has one (the importer's
 * `--label`, the phantom's), else the demo's name or the study folder's.
 */
export const studyLabel = (url: string, manifestLabel?: string) =>
  manifestLabel?.trim() ||
  (url === DEMO_STUDY
    ? 'Demo phantom'
    : decodeURIComponent(url.replace(/\/+$/, '').split('/').pop() ?? url));

/**
 * A study at another origin: the page's security policy lets it connect to its own origin only
 * (and the sealed session's ws/wss), so a fetch there fails before any HTTP status — say that,
 * and what works instead, rather than "Failed to fetch".
 */
function crossOrigin(url: string, e: unknown): Error {
  const target = new URL(url, location.href);
  if (target.origin === location.origin) return e as Error;
  return new Error(
    `${target.origin} is another origin than this app's (${location.origin}): the page's Content-Security-Policy (connect-src 'self') does not let it fetch studies from there, with or without CORS. Serve the study from the app's own origin (npm start -- --study <dir>, or beside dist/web), open its folder with Open folder…, or let a session's peer share it`,
  );
}

export interface OpenedStudy {
  study: Study;
  label: string;
  shown: string;
}

/** A study kept from an earlier fetch, if it is complete and still what its id says. */
async function openKept(id: string): Promise<OpenedStudy | null> {
  const k = await keptStudy(id);
  if (!k?.complete) return null;
  const study = await openStudy(keptSource(id));
  if (study.identity.id !== id) return null;
  return fromSession(study, 'fetched from a session earlier, kept on this machine');
}

/**
 * A study that came from a session's peers, named as its package names itself (the manifest's
 * label, its phases and heart rate) so every participant sees which study it is, not only its
 * checksum.
 */
function fromSession(study: Study, how: string): OpenedStudy {
  const m = study.manifest;
  const name = m.label?.trim() || `Study ${study.identity.id.slice(0, 12)}`;
  const phases = m.modalities.mr?.phaseTimes.length ?? 0;
  const echo = m.modalities.us ? `, ${m.modalities.us.phaseTimes.length} ultrasound` : '';
  const primary = channelName('mr', primaryImage(m.modalities.mr).scanner);
  return {
    study,
    label: name,
    shown: `${name} · ${phases} ${primary} phases${echo}, ${m.heartRateBpm} bpm (${how})`,
  };
}

export async function openPageStudy(studyUrl: string): Promise<OpenedStudy> {
  if (studyUrl.startsWith(KEPT_PREFIX)) {
    const kept = await openKept(studyUrl.slice(KEPT_PREFIX.length));
    if (!kept) throw new Error('that study is no longer kept on this machine');
    return kept;
  }
  if (studyUrl !== LOCAL_STUDY) {
    const study = await openStudy(fetchSource(studyUrl)).catch((e: unknown) => {
      throw crossOrigin(studyUrl, e);
    });
    const label = studyLabel(studyUrl, study.manifest.label);
    return { study, label, shown: label };
  }
  const picked = await loadPicked();
  if (!picked) throw new Error('the picked folder is gone');
  const study = await openStudy(filesSource(picked));
  // The study's own label where its manifest has one; the folder's name is shown beside it.
  const own = study.manifest.label?.trim();
  return {
    study,
    label: own || picked.label,
    shown:
      own && own !== picked.label ? `Folder: ${picked.label} (${own})` : `Folder: ${picked.label}`,
  };
}

/**
 * The study for a page whose invite may name one. `offer` tells the user which study the session
 * reviews and why theirs is not it, and resolves true to fetch it from the peers (then `fetch`),
 * false to review the page's own study without the session (the invite is dropped).
 */
export async function openForSession(o: {
  studyUrl: string;
  invite: Invite | null;
  offer(want: StudyIdentity, why: string): Promise<boolean>;
  fetch(want: StudyIdentity): Promise<Study>;
}): Promise<OpenedStudy | Error> {
  const own = await openPageStudy(o.studyUrl).catch((e: Error) => e);
  const want = o.invite?.study;
  if (!want || (!(own instanceof Error) && own.study.identity.id === want.id)) return own;
  const kept = await openKept(want.id).catch(() => null);
  if (kept) return kept;
  const why =
    own instanceof Error
      ? `This window cannot open its own study (${own.message}).`
      : `The study open here (${own.label}) is another study: the session’s edits would land on the wrong dataset.`;
  if (!(await o.offer(want, why))) {
    history.replaceState(null, '', location.pathname + location.search);
    return own;
  }
  return fromSession(await o.fetch(want), 'from the session’s peers');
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
      usRegistered: hasUs && !!m.registration && m.registration.method !== 'none',
      minSpacingMm: Math.min(...mrGrid.spacing),
      mrLayout: mrGridLayout(m.channels.map((c) => c.id)),
      image: primaryImage(m.modalities.mr),
    },
    mrDims: mrGrid.dims,
    home,
    base,
  };
}

/**
 * A cine study without masks gets its MR table from its own histogram (lut.ts's autoMrTable:
 * the bright blood pool opaque, the rest clear), so the heart shows on first open. It is the
 * study's default (base), every peer computes the same one, and a preset chosen or a table
 * edited in the document replaces it. A CT needs none: its bytes are HU, and its presets,
 * defined in HU, show the blood pool as they are.
 */
export function autoTable(
  study: Study,
  base: SceneState,
  res: Residency,
  projection: { project(): void },
): void {
  if (study.manifest.channels.some((c) => c.kind === 'mask')) return;
  if (primaryImage(study.manifest.modalities.mr).scanner === 'CT') return;
  const d = res.mrData[0];
  if (!d) return;
  const h = new Uint32Array(256);
  const { components, texel } = res.mrLayout;
  for (let i = texel.mr!; i < d.length; i += components) h[d[i]!]!++;
  const points = autoMrTable(h);
  if (!points) return;
  base.channels.mr.points = points;
  projection.project();
}
