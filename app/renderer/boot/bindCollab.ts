/**
 * The collaboration side of the page: the Session and Comments panels with their host (camera,
 * phase, anchor), the camera and pointer published to presence, an invite in the fragment
 * joined (never sent to a server), and local persistence of the document per room.
 */
import type { V3 } from '../../shared/math/vec3.ts';
import { parseInvite } from '../../shared/scene/invite.ts';
import type { CameraPose } from '../../shared/scene/sceneDoc.ts';
import type { AppContext } from '../context/appContext.ts';
import { cameraOf, setCameraOf, toViewport } from '../gpu/cameraView.ts';
import type { StudyIdentity } from '../../shared/study/identity.ts';
import { createCollabPanel, type CollabPanel } from '../collab/panel.ts';
import { attachPersistence, soloKey, type Persistence } from '../collab/persistence.ts';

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
    relays: string[];
    viewport: HTMLElement;
    /** The anatomy point of the last click (a new comment's anchor). */
    anchor: () => V3 | null;
    /** Store the document locally (`?persist=0`: the sync bench measures without it). */
    persist: boolean;
    /** The study's own key, for a review without a shared session. */
    studyUrl: string;
    manifestDigest: string;
    /** The open study: sessions name it; an invite for another reloads the page onto it. */
    study: StudyIdentity;
  },
): CollabBinding {
  const { viewer, session, projection: pj } = ctx;
  const cameraPose = () => cameraOf(viewer);
  const panel = createCollabPanel({
    session,
    signal: opts.signal,
    relays: opts.relays,
    viewport: opts.viewport,
    camera: cameraPose,
    setCamera: (c) => setCameraOf(viewer, c),
    project: (p) => toViewport(viewer, p),
    phase: () => (pj.shown.playback.playing ? pj.position() : pj.shown.playback.phaseAtAnchor),
    // A comment's phase: everyone's, or this window's while it looks alone.
    showPhase: (phase) =>
      ctx.playback.write({
        playing: false,
        phaseAtAnchor: Math.floor(phase),
        anchorTime: session.clock.now(),
      }),
    anchor: opts.anchor,
    quarantined: () => pj.quarantined,
    study: opts.study,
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

  const persisted = persistRooms(ctx, opts);
  // An invite in the fragment (never sent to any server) joins its room while the study loads.
  // One document per room: an invite followed in this window once it is open — from another
  // room, or from a review alone — opens a new page (the room's own document and persistence)
  // instead of joining this document to that room: a solo review's comments never reach a
  // room's members unless its user starts a session from it.
  const joinFromFragment = (e?: HashChangeEvent) => {
    try {
      const invite = parseInvite(location.hash);
      const current = session.status().invite;
      if (!invite || invite.room === current?.room) return;
      // Followed later, another room, or a session about another study: the page opens anew.
      if (e || current || (invite.study && invite.study.id !== opts.study.id))
        return void location.reload();
      session.join(invite).catch((e: Error) => panel.notice(e.message));
    } catch (e) {
      panel.notice((e as Error).message);
    }
  };
  joinFromFragment();
  window.addEventListener('hashchange', joinFromFragment);
  const offRole = bindReadOnly(ctx, panel.root);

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
      offRole();
      for (const p of persisted.values()) p.destroy();
    },
  };
}

/**
 * A viewer link's page is visibly read-only: every control that writes the document is disabled
 * (the session section, which is presence, and the buttons marked `data-reads` stay usable), and
 * the body carries `data-role="viewer"`. The session refuses a viewer's writes in any case.
 */
function bindReadOnly(ctx: AppContext, sessionRoot: HTMLElement): () => void {
  const apply = () => {
    const viewer = ctx.session.status().role === 'viewer';
    document.body.dataset.role = ctx.session.status().role ?? 'solo';
    if (!viewer) return;
    for (const root of [document.getElementById('panel'), document.getElementById('playback')])
      for (const c of root?.querySelectorAll<HTMLInputElement>('input, select, textarea, button') ??
        [])
        if (!sessionRoot.contains(c) && !c.hasAttribute('data-reads') && !c.disabled) {
          c.disabled = true;
          c.dataset.readOnly = '';
        }
  };
  apply();
  ctx.session.on(apply);
  return () => undefined;
}

/**
 * Local persistence (SQLite through main in Electron, IndexedDB in the browser), per room: a
 * study reviewed alone persists under a local key, a shared session under its room. Edits are
 * stored at once, offline too.
 */
function persistRooms(
  ctx: AppContext,
  opts: { persist: boolean; studyUrl: string; manifestDigest: string },
): Map<string, Persistence> {
  const { session, doc } = ctx;
  const persisted = new Map<string, Persistence>();
  // A document that already holds state (synced while the study was fetched from the peers)
  // is stored whole first.
  const persist = (key: string, seed = doc.store.clients.size > 0) => {
    if (opts.persist && !persisted.has(key)) persisted.set(key, attachPersistence(doc, key, seed));
  };
  let inviteRoom: string | null = null;
  try {
    inviteRoom = parseInvite(location.hash)?.room ?? null;
  } catch {
    /* reported when the invite is joined */
  }
  const solo = soloKey(opts.studyUrl, opts.manifestDigest);
  persist(inviteRoom ?? solo);
  // A solo review that becomes a session: from then on it is the room's document only (the solo
  // log does not take the colleagues' edits); the room's log starts with the whole state.
  session.on(() => {
    const room = session.status().invite?.room;
    if (!room || persisted.has(room)) return;
    const mine = persisted.get(solo);
    mine?.destroy();
    persisted.delete(solo);
    persist(room, !!mine);
  });
  return persisted;
}
