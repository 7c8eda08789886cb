/**
 * Send Plan to PACS… wired (browser build, issue 32): the Closure plan section's control
 * (ui/sendPlan.ts) sends to the server the Open from PACS section names, with its credentials
 * (ui/pacsPanel.ts `target`), the open study's plan: the report's input as Plan report makes it
 * (reportAction.ts), its PDF made in the page (plan/reportPdfPage.ts), then the export
 * (import/pacsSend.ts). The desktop app has no Open from PACS section yet, so no such button.
 */
import type { Study } from '../../shared/study/reader.ts';
import { redactUrl, type DicomWebServer } from '../import/pacsClient.ts';
import { createSendPlan } from '../ui/sendPlan.ts';
import type { PlanPanel } from '../ui/planPanel.ts';
import type { ReportAction } from './reportAction.ts';

/** Where a send goes: the server and its credentials, or why there is none. */
export interface PacsTarget {
  target(): { server: DicomWebServer } | { problem: string };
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
      return 'problem' in t ? t : { server: redactUrl(t.server.url), into };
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
        server: t.server,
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
