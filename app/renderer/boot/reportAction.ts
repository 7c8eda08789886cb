/**
 * The Plan report button (and File › Plan Report… in the desktop app): build the report from the
 * open session (reportBuilder.ts); in the desktop app main asks where to keep it and writes the
 * HTML and its PDF (printToPDF), in the browser build it downloads as one HTML file (its PDF is
 * the browser's print of it, or `npm run report`'s).
 */
import type { Comment } from '../../shared/scene/sceneDoc.ts';
import { readPresence } from '../../shared/scene/presence.ts';
import { fingerprint } from '../../shared/trust/keys.ts';
import { fromB64url } from '../../shared/trust/bytes.ts';
import type { Study } from '../../shared/study/reader.ts';
import type { AppContext } from '../context/appContext.ts';
import { deviceIdentity } from '../collab/identity.ts';
import { desktopHost } from '../dom/desktopHost.ts';
import type { Residency } from '../gpu/residency.ts';
import type { PlanPanel } from '../ui/planPanel.ts';
import { buildReportInput } from '../plan/reportBuilder.ts';
import { reportHtml, type ReportInput } from '../../shared/plan/report.ts';

export interface ReportAction {
  /** The report's input now (the probe's and the CLIs' entry: the HTML and the DICOM SR). */
  input(): Promise<ReportInput>;
  setResidency(r: Residency): void;
}

export function bindReport(
  ctx: AppContext,
  plan: PlanPanel,
  study: Study,
  label: () => string,
  /** The comments the Comments section shows (each as its author last signed it). */
  shownComments: () => Record<string, Comment> | null = () => null,
): ReportAction {
  let residency: Residency | null = null;
  async function input(): Promise<ReportInput> {
    const { plan: p, fit } = plan.current();
    if (!p || !fit || !residency) throw new Error('the plan is still being measured');
    const name = readPresence(ctx.session.awareness.getLocalState())?.user.name ?? 'this user';
    const id = await deviceIdentity().catch(() => null);
    const print = id ? await fingerprint(fromB64url(id.publicKey)) : null;
    const role = ctx.session.status().role ?? (ctx.session.canWrite() ? 'editor' : 'viewer');
    return buildReportInput(
      ctx,
      residency,
      p,
      fit,
      { label: label(), checksum: study.identity.id, heartRateBpm: study.manifest.heartRateBpm },
      { name, fingerprint: print, role: `${role} (this report's author)` },
      shownComments(),
    );
  }
  const host = desktopHost();
  const run = () =>
    void input().then(
      async (r) => {
        const html = reportHtml(r);
        if (host) {
          // The desktop app: main asks where, and writes the HTML and its PDF.
          const path = await host.reportSave(html);
          plan.say(path ? `Plan report saved: ${path} (and its PDF)` : 'Plan report not saved.');
          return;
        }
        const a = document.createElement('a');
        a.href = URL.createObjectURL(new Blob([html], { type: 'text/html' }));
        a.download = `atrium-plan-${new Date().toISOString().slice(0, 10)}.html`;
        a.click();
        setTimeout(() => URL.revokeObjectURL(a.href), 60_000);
        plan.say('Plan report downloaded (print it from the browser for a PDF).');
      },
      (e: Error) => plan.say(`The report could not be made: ${e.message}`),
    );
  plan.onReport(run);
  host?.onMenu((command) => {
    if (command === 'plan-report') run();
  });
  return {
    input,
    setResidency(r) {
      residency = r;
    },
  };
}
