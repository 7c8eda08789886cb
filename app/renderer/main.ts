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
import { gridBounds } from '../shared/render/volumeGeometry.ts';
import { defaultScene, type SceneState } from '../shared/scene/sceneDoc.ts';
import { HEART_RATE_BPM } from '../shared/scene/fields.ts';
import { StudyError } from '../shared/study/schema.ts';
import type { V3 } from '../shared/occluder/sdf.ts';
import { axisToQuaternion } from '../shared/occluder/pose.ts';
import type { AppContext } from './appContext.ts';
import { bindCollab } from './collab/bindCollab.ts';
import { isDesktopHost } from './collab/persistence.ts';
import { createSession, type Transport } from './collab/session.ts';
import { calibratedWallClock } from './collab/wallClock.ts';
import { installProbe, type BootStatus } from './probe.ts';
import { startResidency } from './residency.ts';
import { createCommitter } from './scene/commits.ts';
import { createSceneProjection } from './scene/sceneProjection.ts';
import { DEMO_STUDY, openPageStudy } from './studyOpen.ts';
import { createChannelsPanel } from './ui/channelsPanel.ts';
import { createClippingPanel } from './ui/clippingPanel.ts';
import { createDevicePanel } from './ui/devicePanel.ts';
import { createImportPanel } from './ui/importPanel.ts';
import { createPlaybackBar } from './ui/playbackBar.ts';
import { createRenderingPanel } from './ui/renderingPanel.ts';
import { createStudyPicker } from './ui/studyPicker.ts';
import { bindViewportInput } from './ui/viewportInput.ts';
import { createViewer } from './viewer.ts';

const $ = (id: string) => document.getElementById(id)!;
const params = new URLSearchParams(location.search);
const studyUrl = params.get('study') ?? DEMO_STUDY;
const transport = (['direct', 'relay'].find((t) => t === params.get('transport')) ??
  'auto') as Transport;
/** Tests and the sync bench: a deliberately wrong local clock, to show the session clock works. */
const clockSkewMs = Number(params.get('clockSkewMs') ?? 0) || 0;
const status: BootStatus = { ready: false, allResident: false, error: null, study: null };
const probe = params.get('probe') === '1' ? installProbe(status) : null;

const setStatus = (text: string) => ($('status').textContent = text);
function showError(message: string) {
  $('error').hidden = false;
  $('error').textContent = message;
  setStatus('Error');
  status.error = message;
}

async function boot(): Promise<() => void> {
  const panel = $('panel');
  const viewer = createViewer($('viewport'), Number(params.get('dpr') ?? devicePixelRatio) || 1);
  viewer.on('shaderError', showError);
  // The Study section (and the browser build's Import, run in a Web Worker) exist before the
  // study opens, so a study that fails can be replaced.
  const picker = createStudyPicker({ desktop: isDesktopHost() });
  const importer = isDesktopHost() ? null : createImportPanel({ open: picker.open });
  panel.append(picker.root, ...(importer ? [importer.root] : []));
  setStatus('Loading study…');
  const opened = await openPageStudy(studyUrl).catch((e: Error) => e);
  if (opened instanceof Error) {
    showError(`Cannot open study: ${opened.message}`);
    return () => viewer.dispose();
  }
  const { study } = opened;
  picker.show(opened.shown);
  const m = study.manifest;
  const mrGrid = m.grids[m.modalities.mr!.grid]!;
  const hasUs = !!m.modalities.us && m.channels.some((c) => c.id === 'us');
  const timing = {
    mrTimes: m.modalities.mr!.phaseTimes,
    usTimes: m.modalities.us?.phaseTimes ?? [],
    hasUs,
    minSpacingMm: Math.min(...mrGrid.spacing),
  };
  status.study = { label: opened.label, mrPhases: timing.mrTimes.length, mrDims: mrGrid.dims };

  const wallNow = calibratedWallClock();
  const session = createSession({
    transport,
    iceServers: params.getAll('ice').map((urls) => ({ urls })), // none by default: host candidates
    localNow: () => wallNow() + clockSkewMs,
  });
  // The device starts at the centre of the MR volume, its axis along +x (patient left: roughly
  // right atrium → left atrium); the user moves it onto the defect.
  const home = () => ({ position: gridBounds(mrGrid).center as V3, axis: [1, 0, 0] as V3 });
  /** What the document does not hold yet comes from the study. */
  const base: SceneState = defaultScene();
  base.playback.bpm = Math.min(HEART_RATE_BPM.max, Math.max(HEART_RATE_BPM.min, m.heartRateBpm));
  base.occluder.position = [...home().position];
  base.occluder.rotation = axisToQuaternion(home().axis);
  base.channels.us.visible &&= hasUs;
  const { doc, origin: me } = session;
  const projection = createSceneProjection({
    doc,
    awareness: session.awareness,
    now: () => session.clock.now(),
    base,
    viewer,
    timing,
  });
  const ctx: AppContext = {
    doc,
    me,
    session,
    viewer,
    projection,
    commits: createCommitter(),
    timing,
    home,
  };

  const channels = createChannelsPanel(ctx);
  const rendering = createRenderingPanel(ctx);
  const clipping = createClippingPanel(ctx);
  const device = createDevicePanel(ctx, $('viewport'));
  const playback = createPlaybackBar(ctx, $('playback'), m.ecg?.samplesMv);
  const input = bindViewportInput(ctx, { device, playback });
  const collab = bindCollab(ctx, {
    signal: params.get('signal') ?? 'ws://127.0.0.1:4444', // an invite names its own
    viewport: $('viewport'),
    anchor: () => input.lastPick,
    persist: params.get('persist') !== '0',
    studyUrl,
    manifestDigest: study.order[0]?.sha256 ?? '',
  });
  input.onPointer((p) => collab.panel.publishPointer(p));
  panel.prepend(collab.panel.root);
  panel.append(channels.root, rendering.root, clipping.root, device.root, device.caliperRoot);
  panel.append(collab.panel.comments, ...(importer ? [importer.root] : [])); // a rare action: last
  viewer.on('interaction', (active) => projection.setSession({ interacting: active }));

  // ---- data: every phase resident once, phase 0 first ----
  const { residency, done } = startResidency(study, viewer.renderer, {
    onPhase(_kind, _phase, loaded, total) {
      setStatus(
        loaded < total
          ? `Loading phases… ${loaded}/${total} volumes resident`
          : `${timing.mrTimes.length} MR phases${hasUs ? ` + ${timing.usTimes.length} ultrasound volumes` : ''} resident · ${projection.shown.playback.bpm} bpm`,
      );
      if (!status.ready && residency.mr[0] && (!hasUs || residency.us[0])) {
        channels.setHistograms(residency);
        projection.start(residency);
        input.setResidency(residency);
        viewer.renderNow();
        status.ready = true;
      } else if (status.ready) projection.rangesGrew();
    },
  });
  probe?.attach({ ctx, residency, collab, device, playback, input, wallNow });
  await done.catch((e: unknown) =>
    showError(
      `Cannot load study data: ${e instanceof StudyError ? e.message : String((e as Error).message)}`,
    ),
  );
  if (!status.error) status.allResident = true;
  return () => {
    for (const part of [input, collab, playback, device, clipping, rendering, channels])
      part.dispose();
    projection.dispose();
    ctx.commits.dispose();
    session.destroy();
    viewer.dispose();
  };
}

boot().catch((e: unknown) => showError(`Unexpected error: ${(e as Error).message}`));
