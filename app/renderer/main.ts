/**
 * Renderer entry, shared by the Electron window and the browser build. It only wires: open the
 * study (?study=<url>, default the demo phantom), build the viewer, the scene projection (the
 * one writer of the render config), the panels, the collaboration and persistence, stream the
 * phases in (phase 0 first) and hand back one disposer. `?probe=1` installs the test probe.
 *
 * State ownership (DESIGN.md): the document scope lives in the scene Y.Doc, written by the
 * panels through the typed writers with this user's origin; presence (pointer, camera, a drag)
 * in Awareness; the quality preset and the camera when not following are session-local.
 */
import type { Study } from '../shared/study/reader.ts';
import { StudyError } from '../shared/study/schema.ts';
import { channelName } from '../shared/schema/channels.ts';
import type { AppContext } from './context/appContext.ts';
import { isDesktopHost } from './dom/desktopHost.ts';
import type { Session } from './collab/session.ts';
import { newSession, pageInvite } from './boot/pageSession.ts';
import { createStudyShare } from './collab/studyShare.ts';
import { storageBudget } from './study/studyLibrary.ts';
import { calibratedWallClock } from './collab/wallClock.ts';
import { installProbe, type BootStatus } from './probe/probe.ts';
import { onGpu, residencyOptions, startResidency, type Residency } from './gpu/residency.ts';
import { createCommitter } from './scene/commits.ts';
import { mountPanels } from './boot/mountPanels.ts';
import { createPlaybackControl } from './scene/playbackControl.ts';
import { createSceneProjection } from './scene/sceneProjection.ts';
import { autoTable, DEMO_STUDY, openForSession, studyScene } from './study/studyOpen.ts';
import { assign } from './dom/dom.ts';
import { createImportPanel } from './ui/importPanel.ts';
import { createPacsPanel } from './ui/pacsPanel.ts';
import { createShortcuts } from './ui/shortcuts.ts';
import { createStudyPicker } from './ui/studyPicker.ts';
import { createViewer, type Viewer } from './gpu/viewer.ts';

const $ = (id: string) => document.getElementById(id)!;
const params = new URLSearchParams(location.search);
const studyUrl = params.get('study') ?? DEMO_STUDY;
const loadTimes = { firstFrameMs: null, allResidentMs: null };
const status: BootStatus = {
  ready: false,
  allResident: false,
  loadTimes,
  error: null,
  study: null,
};
const probe = params.get('probe') === '1' ? installProbe(status) : null;

/** The header line; written only when it says something else (every scene change asks). */
const setStatus = (text: string) => assign($('status'), 'textContent', text);
function showError(message: string) {
  $('error').hidden = false;
  $('error').textContent = message;
  setStatus('Error');
  status.error = message;
}

/** The app's context for an open study: session, projection, commit throttle. */
function contextFor(
  viewer: Viewer,
  { timing, home, base }: ReturnType<typeof studyScene>,
  session: Session,
): AppContext {
  const projection = createSceneProjection({
    doc: session.doc,
    awareness: session.awareness,
    now: () => session.clock.now(),
    base,
    viewer,
    timing,
  });
  const commits = createCommitter();
  const { doc, origin: me } = session;
  const playback = createPlaybackControl(doc, me, projection);
  return { doc, me, session, viewer, projection, commits, playback, timing, home };
}

/** Stream every phase in (phase 0 first); start drawing once phase 0 is resident. */
function loadPhases(ctx: AppContext, study: Study, onFirst: (res: Residency) => void) {
  const { timing, projection, viewer } = ctx;
  const us = timing.hasUs ? ` + ${timing.usTimes.length} ultrasound volumes` : '';
  // The header follows the heart rate as it changes, here or at a colleague's.
  const coarse = () =>
    residency.level > 0
      ? ` · at 1/${2 ** residency.level} resolution (${residency.mrGrid.dims.join('×')}) to fit the GPU budget`
      : '';
  const line = () =>
    residency.loaded < residency.total
      ? `Loading phases… ${residency.loaded}/${residency.total} volumes resident${coarse()}`
      : `${timing.mrTimes.length} ${channelName('mr', timing.image.scanner)} phases${us} resident (${onGpu(residency.residentBytes)})${coarse()} · ${projection.shown.playback.bpm} bpm${timing.hasUs && !timing.usRegistered ? ' · ultrasound not registered' : ''}`;
  projection.on('change', () => void (status.error || setStatus(line())));
  const bar = $('load') as HTMLProgressElement;
  const { residency, done } = startResidency(
    study,
    viewer.renderer,
    {
      onPhase() {
        setStatus(line());
        bar.max = residency.total;
        bar.value = residency.loaded;
        bar.hidden = residency.loaded >= residency.total;
        if (!status.ready && residency.mr[0] && (!timing.hasUs || residency.us[0])) {
          onFirst(residency);
          projection.start(residency);
          viewer.renderNow();
          status.loadTimes.firstFrameMs = performance.now();
          status.ready = true;
        } else if (status.ready) projection.rangesGrew();
      },
    },
    residencyOptions(params),
  );
  // The first frame's programs compile while phase 0 loads.
  viewer.precompile(projection.params);
  return { residency, done };
}

async function boot(): Promise<() => void> {
  const viewer = createViewer($('viewport'), Number(params.get('dpr') ?? devicePixelRatio) || 1, {
    targetFrameMs: Number(params.get('targetFrameMs')) || undefined, // tests and the bench
    adaptive: params.get('adaptive') !== '0',
    draw: params.get('render') !== '0', // the sync bench: peers that do not render
  });
  viewer.on('shaderError', showError);
  // The Study section (and the browser build's Import, run in a Web Worker) exist before the
  // study opens, so a study that fails can be replaced.
  createShortcuts(document.querySelector('header')!);
  const picker = createStudyPicker({ desktop: isDesktopHost() });
  // Open from PACS in both (the desktop's through main); Import is the browser's (File ▸ Import).
  const pacs = createPacsPanel(picker);
  const imports = isDesktopHost() ? [pacs] : [createImportPanel(picker), pacs];
  $('panel').append(picker.root, ...imports.map((p) => p.root));
  setStatus('Loading study…');
  const wallNow = calibratedWallClock();
  const session = newSession(params, wallNow);
  // `?transferHighWaterKB=`: bench:transfer measures what the sender's queue costs the session.
  const highWater = Number(params.get('transferHighWaterKB')) * 1024 || undefined;
  const share = createStudyShare(session, { highWaterBytes: highWater });
  probe?.attachShare(share);
  const opened = await openForSession({
    studyUrl,
    invite: pageInvite(),
    offer: async (want, why) => {
      setStatus('The session reviews another study');
      const budget = await storageBudget(Number(params.get('studyBudgetMB')) || null);
      return picker.sharing.offer(want, why, budget);
    },
    fetch: async (want) => {
      setStatus('Fetching the study from the session’s peers…');
      picker.sharing.watch(share);
      await session.join(pageInvite()!);
      return share.fetch(want, await storageBudget(Number(params.get('studyBudgetMB')) || null));
    },
  }).catch((e: Error) => e);
  if (opened instanceof Error) {
    showError(`Cannot open study: ${opened.message}`);
    return () => viewer.dispose();
  }
  const { study } = opened;
  picker.show(opened.shown);
  session.setStudy(study.identity.id);
  share.serve(study);
  picker.sharing.attach(share, study.identity);
  const scene = studyScene(study);
  const ctx = contextFor(viewer, scene, session);
  status.study = {
    label: opened.label,
    id: study.identity.id,
    mrPhases: scene.timing.mrTimes.length,
    mrDims: scene.mrDims,
  };
  const ui = mountPanels(ctx, study, imports, {
    signal: params.get('signal') ?? 'ws://127.0.0.1:4444', // an invite names its own
    relays: (params.get('relays') ?? '').split(',').filter(Boolean),
    persist: params.get('persist') !== '0',
    studyUrl,
    slices: params.get('slices') === '1',
    label: opened.label,
    pacs,
  });
  viewer.on('interaction', (active) => ctx.projection.setSession({ interacting: active }));
  const { residency, done } = loadPhases(ctx, study, (res) => {
    ui.channels.setHistograms(res);
    autoTable(study, scene.base, res, ctx.projection); // a mask-less cine: a table that shows it
    ui.input.setResidency(res);
    ui.views.setResidency(res);
    ui.report.setResidency(res);
  });
  probe?.attach({ ctx, residency, wallNow, ...ui });
  await done.catch((e: unknown) =>
    showError(
      `Cannot load study data: ${e instanceof StudyError ? e.message : (e as Error).message}`,
    ),
  );
  if (!status.error) {
    status.loadTimes.allResidentMs = performance.now();
    status.allResident = true;
    ui.plan.start(residency); // the closure plan measures every phase
  }
  return () => {
    ui.dispose();
    ctx.projection.dispose();
    ctx.commits.dispose();
    share.dispose();
    ctx.session.destroy();
    viewer.dispose();
  };
}

boot().catch((e: unknown) => showError(`Unexpected error: ${(e as Error).message}`));
