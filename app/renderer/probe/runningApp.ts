/**
 * What the probe is handed once the study is open (probe.ts's `attach`): the app context and
 * the panels, bindings and residency its hooks read. Its own module so that the probe's hook
 * files (probe.ts, probeSlices.ts) import it without importing each other.
 */
import type { AppContext } from '../context/appContext.ts';
import type { CollabBinding } from '../boot/bindCollab.ts';
import type { Residency } from '../gpu/residency.ts';
import type { DevicePanel } from '../ui/devicePanel.ts';
import type { PlaybackBar } from '../ui/playbackBar.ts';
import type { ViewportInput } from '../ui/viewportInput.ts';
import type { SliceViews } from '../ui/sliceViews.ts';
import type { ViewsPanel } from '../ui/viewsPanel.ts';
import type { PlanPanel } from '../ui/planPanel.ts';
import type { ReportAction } from '../boot/reportAction.ts';

export interface RunningApp {
  ctx: AppContext;
  slices: SliceViews;
  views: ViewsPanel;
  residency: Residency;
  collab: CollabBinding;
  device: DevicePanel;
  playback: PlaybackBar;
  input: ViewportInput;
  plan: PlanPanel;
  report: ReportAction;
  /** The calibrated wall clock, ms. */
  wallNow(): number;
}
