/**
 * Send Plan to PACS… in the Closure plan section (issue 32; the browser build and the desktop
 * app, where main sets no download path, so Electron asks where with its save dialog): the
 * button beside Plan report; a confirmation that names the server and the study the plan goes into (new
 * series there: a clinical record is written, so it is asked once); a status line while it
 * runs (reading the study from the PACS, making the report, writing the objects, the STOW);
 * then the series sent and the study, or the failure naming the server and the cause with the
 * three files as downloads (nothing lost); the warnings of the export either way. What it runs
 * is import/pacsSend.ts; where it sends, boot/sendPlanAction.ts.
 */
import { el } from '../dom/dom.ts';
import type { PlanFile, SendOutcome } from '../import/pacsSend.ts';

export interface SendPlanControl {
  button: HTMLButtonElement;
  /** The confirmation, the status, the warnings and the downloads: under the section's actions. */
  below: HTMLElement;
  /** The plan is measured (or not): the button follows Plan report's. */
  ready(on: boolean): void;
  dispose(): void;
}

const kB = (n: number) => `${(n / 1024).toFixed(0)} kB`;

export function createSendPlan(o: {
  /** Where the plan would go: the server (redacted) and the study; or why it cannot be sent. */
  where(): { server: string; into: string } | { problem: string };
  send(onStep: (text: string) => void): Promise<SendOutcome>;
}): SendPlanControl {
  const button = el('button', { type: 'button', disabled: '' }, 'Send Plan to PACS…');
  const question = el('p');
  const go = el('button', { type: 'button' }, 'Send');
  const cancel = el('button', { type: 'button' }, 'Cancel');
  const confirm = el(
    'div',
    { role: 'group', 'aria-label': 'Send the plan to the PACS' },
    question,
    el('div', { class: 'row' }, go, cancel),
  );
  confirm.hidden = true;
  const status = el('p', { role: 'status', 'aria-label': 'Send status' });
  const sent = el('ul', { 'aria-label': 'Series sent' });
  const warnings = el('ul', { class: 'plan-warnings', 'aria-label': 'Send warnings' });
  const problem = el('p', { class: 'study-problem', role: 'alert' });
  const downloads = el('p', { class: 'row', 'aria-label': 'Plan files to download' });
  const below = el(
    'div',
    { class: 'plan-send' },
    confirm,
    status,
    sent,
    warnings,
    problem,
    downloads,
  );
  let ready = false,
    busy = false;
  let urls: string[] = [];
  const enable = () => void (button.disabled = !ready || busy);

  const clear = () => {
    for (const u of urls) URL.revokeObjectURL(u);
    urls = [];
    for (const e of [sent, warnings, downloads]) e.replaceChildren();
    problem.textContent = status.textContent = '';
    problem.hidden = true;
  };
  const refuse = (text: string) => {
    problem.hidden = false;
    problem.textContent = text;
  };
  /** The files as Blob links, named as they would be in a folder. */
  const offer = (files: readonly PlanFile[]) => {
    if (!files.length) return;
    downloads.replaceChildren(
      'Download: ',
      ...files.map((f) => {
        const href = URL.createObjectURL(
          new Blob([f.bytes as Uint8Array<ArrayBuffer>], { type: 'application/dicom' }),
        );
        urls.push(href);
        return el('a', { href, download: f.name }, `${f.name} (${kB(f.bytes.length)})`);
      }),
    );
  };
  const warn = (list: readonly string[]) =>
    warnings.replaceChildren(...list.map((w) => el('li', { class: 'caution' }, w)));

  button.addEventListener('click', () => {
    clear();
    const w = o.where();
    if ('problem' in w) return refuse(`Not sent: ${w.problem}.`);
    question.textContent = `Send the plan — its measurements (SR), the masks (SEG) and the report (PDF) — to ${w.server}, as new series of ${w.into}?`;
    confirm.hidden = false;
    go.focus();
  });
  cancel.addEventListener('click', () => void (confirm.hidden = true));
  go.addEventListener('click', () => {
    confirm.hidden = true;
    busy = true;
    enable();
    o.send((text) => void (status.textContent = text))
      .catch((e: unknown): SendOutcome => {
        const problem = e instanceof Error ? e.message : String(e);
        return { ok: false, problem, files: [], warnings: [] };
      })
      .then((r) => {
        busy = false;
        enable();
        warn(r.warnings);
        if (!r.ok) {
          status.textContent = 'Not sent.';
          refuse(r.problem);
          return offer(r.files);
        }
        status.textContent = `Sent to ${r.server} (STOW-RS): ${r.files.length} new series in study ${r.studyInstanceUid}.`;
        sent.replaceChildren(
          ...r.files.map((f) =>
            el(
              'li',
              {},
              `${f.modality}: series ${f.seriesInstanceUid} (${f.name}, ${kB(f.bytes.length)})`,
            ),
          ),
        );
      });
  });
  problem.hidden = true;
  return {
    button,
    below,
    ready(on) {
      ready = on;
      enable();
    },
    dispose: clear,
  };
}
