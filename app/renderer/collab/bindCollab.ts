/**
 * The collaboration side of the page: the Session and Comments panels with their host (camera,
 * phase, anchor), the camera and pointer published to presence, an invite in the fragment
 * joined (never sent to a server), and local persistence of the document per room.
 */
import * as THREE from 'three';
import type { V3 } from '../../shared/occluder/sdf.ts';
import { parseInvite } from '../../shared/scene/invite.ts';
import { setPlayback, type CameraPose } from '../../shared/scene/sceneDoc.ts';
import type { AppContext } from '../appContext.ts';
import { createCollabPanel, type CollabPanel } from './panel.ts';
import { attachPersistence, soloKey, type Persistence } from './persistence.ts';

export interface CollabBinding {
  panel: CollabPanel;
  /** Local persistence adapters in use: key, kind, refused writes. */
  persistence(): { key: string; kind: string; errors: string[] }[];
  cameraPose(): CameraPose;
  dispose(): void;
}

export function bindCollab(
  ctx: AppContext,
  opts: {
    signal: string;
    viewport: HTMLElement;
    /** The anatomy point of the last click (a new comment's anchor). */
    anchor: () => V3 | null;
    /** Store the document locally (`?persist=0`: the sync bench measures without it). */
    persist: boolean;
    /** The study's own key, for a review without a shared session. */
    studyUrl: string;
    manifestDigest: string;
  },
): CollabBinding {
  const { viewer, session, projection: pj, doc, me } = ctx;
  const cameraPose = (): CameraPose => ({
    position: viewer.camera.position.toArray() as V3,
    target: viewer.controls.target.toArray() as V3,
    up: viewer.camera.up.toArray() as V3,
    fov: viewer.camera.fov,
  });
  const setCamera = (c: CameraPose) => {
    viewer.camera.position.fromArray(c.position);
    viewer.camera.up.fromArray(c.up);
    viewer.camera.fov = c.fov;
    viewer.camera.updateProjectionMatrix();
    viewer.controls.target.fromArray(c.target);
    viewer.controls.update();
    viewer.requestRender();
  };
  const toViewport = (p: V3): [number, number] | null => {
    viewer.camera.updateMatrixWorld();
    const v = new THREE.Vector3(...p).project(viewer.camera);
    if (v.z < -1 || v.z > 1) return null;
    const c = viewer.renderer.domElement;
    return [((v.x + 1) / 2) * c.clientWidth, ((1 - v.y) / 2) * c.clientHeight];
  };
  const panel = createCollabPanel({
    session,
    signal: opts.signal,
    viewport: opts.viewport,
    camera: cameraPose,
    setCamera,
    project: toViewport,
    phase: () => (pj.shown.playback.playing ? pj.position() : pj.shown.playback.phaseAtAnchor),
    showPhase: (phase) =>
      setPlayback(
        doc,
        { playing: false, phaseAtAnchor: Math.floor(phase), anchorTime: session.clock.now() },
        me,
      ),
    anchor: opts.anchor,
    quarantined: () => pj.quarantined,
  });

  const offFrame = viewer.on('frame', () => panel.layout());
  const onStart = () => panel.cameraMovedByUser();
  let cameraTimer: ReturnType<typeof setTimeout> | undefined;
  const onCamera = () => {
    if (cameraTimer) return;
    cameraTimer = setTimeout(() => {
      cameraTimer = undefined;
      panel.publishCamera();
    }, 50);
  };
  viewer.controls.addEventListener('start', onStart);
  viewer.controls.addEventListener('change', onCamera);

  // Local persistence (SQLite through main in Electron, IndexedDB in the browser), per room;
  // a study reviewed alone persists under a local key. Edits are stored at once, offline too.
  const persisted = new Map<string, Persistence>();
  const persist = (key: string) => {
    if (opts.persist && !persisted.has(key)) persisted.set(key, attachPersistence(doc, key));
  };
  let inviteRoom: string | null = null;
  try {
    inviteRoom = parseInvite(location.hash)?.room ?? null;
  } catch {
    /* reported by joinFromFragment */
  }
  persist(inviteRoom ?? soloKey(opts.studyUrl, opts.manifestDigest));
  session.on(() => {
    const room = session.status().invite?.room;
    if (room) persist(room);
  });
  // An invite in the fragment (never sent to any server) joins its room while the study loads.
  const joinFromFragment = () => {
    try {
      const invite = parseInvite(location.hash);
      if (invite && invite.room !== session.status().invite?.room) session.join(invite);
    } catch (e) {
      panel.notice((e as Error).message);
    }
  };
  joinFromFragment();
  window.addEventListener('hashchange', joinFromFragment);

  return {
    panel,
    persistence: () =>
      [...persisted.entries()].map(([key, p]) => ({ key, kind: p.kind, errors: [...p.errors] })),
    cameraPose,
    dispose() {
      offFrame();
      clearTimeout(cameraTimer);
      viewer.controls.removeEventListener('start', onStart);
      viewer.controls.removeEventListener('change', onCamera);
      window.removeEventListener('hashchange', joinFromFragment);
      for (const p of persisted.values()) p.destroy();
    },
  };
}
