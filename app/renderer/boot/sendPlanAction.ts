/**
 * Send Plan to PACS… wired (issue 32), in the browser build and the desktop app alike: the
 * Closure plan section's control (ui/sendPlan.ts) sends to the server the Open from PACS section
 * names (ui/pacsPanel.ts `target`: a `PacsDestination` of the page's PACS access — DICOMweb
 * from the page in the browser, main's `pacs:source` and `pacs:store` with the credentials it
 * holds in the desktop), the open study's plan: the report's input as Plan report makes it
 * (reportAction.ts), its PDF made in the page (plan/reportPdfPage.ts), then the export
 * (import/pacsSend.ts). A send that fails offers the files as downloads in both.
 */
import type { Study } from '../../shared/study/reader.ts';
import type { PacsDestination } from '../import/pacsAccess.ts';
import { createSendPlan } from '../ui/sendPlan.ts';
import type { PlanPanel } from '../ui/planPanel.ts';
import type { ReportAction } from './reportAction.ts';

/** Where a send goes: the server and its credentials, or why there is none. */
export interface PacsTarget {
  target(): { destination: PacsDestination } | { problem: string };
}

export function bindSendPlan(
  plan: PlanPanel,
  report: ReportAction,
  study: Study,
  pacs: PacsTarget,
): { dispose(): void } {
  const source = study.manifest.source?.series.find((s) => s.role === 'mr');
  const into = source
    ? `study ${source.studyInstanceUid} (the study it was imported from)`
    : 'a new study with an empty patient (the package was not imported from DICOM: attach it to the patient in the PACS)';
  const control = createSendPlan({
    where() {
      const t = pacs.target();
      return 'problem' in t ? t : { server: t.destination.name, into };
    },
    async send(onStep) {
      const t = pacs.target();
      if ('problem' in t) throw new Error(t.problem);
      // Loaded when first asked for: the export (dcmjs) and the PDF writer (pdf-lib, fontkit)
      // are twice the size of the rest of the page.
      onStep('Loading the export…');
      const [{ sendPlan }, { reportPdfInPage }] = await Promise.all([
        import('../import/pacsSend.ts'),
        import('../plan/reportPdfPage.ts'),
      ]);
      return sendPlan({
        study,
        to: t.destination,
        onStep,
        report: async () => {
          const input = await report.input();
          const pdf = await reportPdfInPage(input);
          return { input, pdf: pdf.bytes, warnings: pdf.warnings };
        },
      });
    },
  });
  plan.addAction(control);
  return control;
}
