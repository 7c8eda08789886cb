/**
 * Every panel and binding of an open study, in the side panel's order, with one disposer: the
 * collaboration's, the channels', rendering, views (with the slice views), clipping, the device,
 * the closure plan (with Send Plan to PACS… where the page has Open from PACS), the caliper,
 * comments, import; the playback bar; the input on the 3D view.
 */
import type { Comment } from '../../shared/scene/sceneDoc.ts';
import type { Study } from '../../shared/study/reader.ts';
import type { AppContext } from '../context/appContext.ts';
import { bindCollab } from './bindCollab.ts';
import { createChannelsPanel } from '../ui/channelsPanel.ts';
import { createClippingPanel } from '../ui/clippingPanel.ts';
import { createDevicePanel } from '../ui/devicePanel.ts';
import { createPlaybackBar } from '../ui/playbackBar.ts';
import { createRenderingPanel } from '../ui/renderingPanel.ts';
import { createSliceViews } from '../ui/sliceViews.ts';
import { bindViewportInput } from '../ui/viewportInput.ts';
import { createViewsPanel } from '../ui/viewsPanel.ts';
import { createPlanPanel } from '../ui/planPanel.ts';
import { createPlanner } from '../plan/planClient.ts';
import { bindReport } from './reportAction.ts';
import { bindSendPlan, type PacsTarget } from './sendPlanAction.ts';
import { studyRimLandmarks } from '../../shared/plan/rims.ts';

const $ = (id: string) => document.getElementById(id)!;

export function mountPanels(
  ctx: AppContext,
  study: Study,
  imports: readonly { root: HTMLElement }[],
  o: {
    signal: string;
    /** Further relays new invites name (`?relays=`). */
    relays: string[];
    persist: boolean;
    studyUrl: string;
    slices: boolean;
    label: string;
    /** Open from PACS, where the page has it: Send Plan to PACS… sends to its server. */
    pacs: PacsTarget | null;
  },
) {
  const mrGrid = study.manifest.grids[study.manifest.modalities.mr!.grid]!;
  const channels = createChannelsPanel(ctx);
  const rendering = createRenderingPanel(ctx);
  const device = createDevicePanel(ctx, $('viewport'));
  // The slice views take the septum from the Views section, measured when first asked for.
  const slices = createSliceViews(ctx, $('viewport').parentElement!, mrGrid, device.caliper, () =>
    views.septum(),
  );
  const views = createViewsPanel(ctx, [slices.controls]);
  const clipping = createClippingPanel(ctx, mrGrid, $('viewport'));
  views.onSeptum((s) => clipping.setSeptum(s?.normal ?? null));
  const playback = createPlaybackBar(ctx, $('playback'), study.manifest.ecg?.samplesMv);
  const input = bindViewportInput(ctx, { device, playback });
  const plan = createPlanPanel(ctx, createPlanner(studyRimLandmarks(study.manifest.landmarks)));
  // The report states the comments as the Comments section shows them (made below).
  let shownComments: () => Record<string, Comment> | null = () => null;
  const report = bindReport(
    ctx,
    plan,
    study,
    () => o.label,
    () => shownComments(),
  );
  const send = o.pacs ? bindSendPlan(plan, report, study, o.pacs) : null;
  input.onPick((p) => {
    if (!plan.pick(p)) slices.setCrosshair(p);
  });
  const collab = bindCollab(ctx, {
    signal: o.signal,
    relays: o.relays,
    viewport: $('viewport'),
    anchor: () => input.lastPick,
    persist: o.persist,
    studyUrl: o.studyUrl,
    manifestDigest: study.order[0]?.sha256 ?? '',
    study: study.identity,
  });
  shownComments = () => collab.panel.shownComments();
  input.onPointer((p, shift) => {
    collab.panel.publishPointer(p);
    if (p && shift) slices.setCrosshair(p); // Shift + hover: the slices follow the pointer
  });
  const panel = $('panel');
  panel.prepend(collab.panel.root);
  panel.append(channels.root, rendering.root, views.root, clipping.root);
  panel.append(device.root, plan.root, device.caliperRoot, collab.panel.comments);
  panel.append(...imports.map((i) => i.root)); // Import, Open from PACS: rare actions, last
  if (o.slices) slices.setOpen(true);
  const parts = [
    input,
    collab,
    playback,
    plan,
    slices,
    device,
    clipping,
    views,
    rendering,
    channels,
    ...(send ? [send] : []),
  ];
  return {
    channels,
    views,
    clipping,
    slices,
    device,
    plan,
    report,
    playback,
    input,
    collab,
    dispose: () => parts.forEach((p) => p.dispose()),
  };
}
