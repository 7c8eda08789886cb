/**
 * The Open from PACS section (browser build, issue 32; Electron's File menu has Import): a
 * DICOMweb server on this page's origin (the `--pacs` forward by default where the app's server
 * has one), its credentials (none, a bearer token, or a user and password; kept in this tab's
 * sessionStorage only — never localStorage, the shared document, a URL or a log), a search of
 * studies, the chosen study's series with the MR cine, ultrasound and labels pre-chosen, then
 * Retrieve: a progress bar in instances and bytes, Cancel, and a Retrieve after a break or a
 * Cancel that fetches only what is missing. The instances go to the same importer a picked
 * DICOM folder goes to, in a Web Worker (a label series, one DICOM SEG, as the study's labels:
 * preprocess/import/segLabels.ts), and the package opens as an import's does. The server and
 * credentials this form names are where the Closure plan's Send Plan to PACS… sends (`target`).
 */
import type { PickedStudy } from '../study/folderSource.ts';
import { ImportCancelled, ImportFailure, startImport } from '../import/importRunner.ts';
import {
  DicomWebError,
  findSeries,
  findStudies,
  forwardPresent,
  forwardUrl,
  keepCredentials,
  keptCredentials,
  lastServer,
  pacsProblem,
  releaseHeld,
  retrievePicked,
  server,
  serverUrl,
  type Credentials,
  type DicomWebServer,
  type StudyHit,
} from '../import/pacsClient.ts';
import { el, section } from '../dom/dom.ts';
import { formatEta } from './importPanel.ts';
import { dicomDate, seriesTable, studyTable } from './pacsTables.ts';

const text = (label: string, attrs: Record<string, string> = {}) => {
  const input = el('input', { type: 'text', ...attrs });
  return { input, root: el('label', {}, label, input) };
};

const kB = (n: number) => (n < 1e6 ? `${(n / 1e3).toFixed(1)} kB` : `${(n / 1e6).toFixed(1)} MB`);

/** The package's label: the study's description and date, never the patient (it travels). */
const studyLabel = (h: StudyHit) =>
  [h.description || 'Study from PACS', h.studyDate ? dicomDate(h.studyDate) : '']
    .join(' ')
    .trim()
    .slice(0, 80);

export function createPacsPanel(opts: { open: (p: PickedStudy) => Promise<boolean> }) {
  const url = text('Server (DICOMweb base URL)', { placeholder: 'same origin, e.g. /pacs' });
  const kind = el('select', { 'aria-label': 'Credentials' });
  for (const [v, t] of [
    ['none', 'none'],
    ['token', 'bearer token'],
    ['basic', 'user and password'],
  ])
    kind.add(new Option(t, v));
  const token = text('Token', { type: 'password', autocomplete: 'off' });
  const user = text('User', { autocomplete: 'username' });
  const password = text('Password', { type: 'password', autocomplete: 'current-password' });
  const name = text('Patient name', { placeholder: 'DOE^J*' });
  const id = text('Patient ID');
  const date = text('Study date', { placeholder: 'YYYYMMDD or YYYYMMDD-YYYYMMDD' });
  const modality = text('Modality', { placeholder: 'MR, US' });
  const description = text('Study description');
  const search = el('button', { type: 'button' }, 'Search PACS');
  const studies = el('div', { class: 'pacs-studies' });
  const seriesBox = el('div', { class: 'pacs-series' });
  const retrieve = el('button', { type: 'button' }, 'Retrieve');
  retrieve.hidden = true;
  const cancel = el('button', { type: 'button' }, 'Cancel retrieve');
  cancel.hidden = true;
  const bar = el('progress', { max: '1', value: '0', 'aria-label': 'Retrieve progress' });
  bar.hidden = true;
  const status = el('p', { class: 'pacs-status', role: 'status' });
  const problem = el('p', { class: 'study-problem', role: 'alert' });
  problem.hidden = true;
  const root = section(
    'Open from PACS',
    url.root,
    el('label', {}, 'Credentials', kind),
    token.root,
    user.root,
    password.root,
    name.root,
    id.root,
    date.root,
    modality.root,
    description.root,
    search,
    studies,
    seriesBox,
    retrieve,
    cancel,
    bar,
    status,
    problem,
  );

  const showKind = () => {
    token.root.hidden = kind.value !== 'token';
    user.root.hidden = password.root.hidden = kind.value !== 'basic';
  };
  kind.addEventListener('change', showKind);
  /** The kept credentials of the server typed, into the form. */
  const fill = () => {
    const c = keptCredentials(url.input.value);
    kind.value = !c ? 'none' : 'token' in c ? 'token' : 'basic';
    token.input.value = c && 'token' in c ? c.token : '';
    user.input.value = c && 'user' in c ? c.user : '';
    password.input.value = c && 'password' in c ? c.password : '';
    showKind();
  };
  url.input.addEventListener('change', fill);
  url.input.value = lastServer() ?? '';
  fill();
  // The forward of the app's own server, where there is one, is the default server.
  if (!url.input.value)
    void forwardPresent().then((yes) => {
      if (yes && !url.input.value) {
        url.input.value = forwardUrl();
        fill();
      }
    });

  const say = (s: string) => ((status.textContent = s), (problem.hidden = true));
  const refuse = (s: string) => {
    problem.hidden = false;
    problem.textContent = s;
  };
  /** The server as the form gives it, its credentials kept for this tab; or why not. */
  const target = (): { server: DicomWebServer } | { problem: string } => {
    const u = serverUrl(url.input.value || '');
    if ('problem' in u) return u;
    const c: Credentials | null =
      kind.value === 'token' && token.input.value
        ? { token: token.input.value }
        : kind.value === 'basic' && user.input.value
          ? { user: user.input.value, password: password.input.value }
          : null;
    keepCredentials(u.url, c);
    return { server: server(u.url, c) };
  };
  const current = () => {
    const t = target();
    if ('problem' in t) return void refuse(t.problem);
    return t.server;
  };

  let busy: AbortController | null = null;
  let cancelImport: (() => void) | null = null;
  let series: ReturnType<typeof seriesTable> | null = null;
  const setBusy = (on: boolean) => {
    for (const i of [search, retrieve, url.input, kind, token.input, user.input, password.input])
      i.disabled = on;
    series?.setDisabled(on);
    cancel.hidden = !on;
    bar.hidden = !on;
  };

  search.addEventListener('click', () => {
    const s = current();
    if (!s) return;
    problem.hidden = true;
    seriesBox.replaceChildren();
    retrieve.hidden = true;
    say('Searching…');
    findStudies(s, {
      patientName: name.input.value.trim(),
      patientId: id.input.value.trim(),
      studyDate: date.input.value.trim().replace(/(\d{4})-(\d{2})-(\d{2})/g, '$1$2$3'),
      modality: modality.input.value.trim().toUpperCase(),
      description: description.input.value.trim(),
      limit: 100,
    }).then(
      (hits) => {
        say(hits.length ? '' : 'No study matches.');
        studies.replaceChildren(studyTable(hits, (h) => showSeries(h)));
      },
      (e: unknown) => {
        say('');
        refuse(pacsProblem(e));
      },
    );
  });

  let study: StudyHit | null = null;
  const showSeries = (h: StudyHit) => {
    const s = current();
    if (!s) return;
    study = h;
    say('Listing the series…');
    seriesBox.replaceChildren();
    retrieve.hidden = true;
    findSeries(s, h.studyInstanceUid).then(
      (all) => {
        if (study !== h) return;
        series = seriesTable(all);
        seriesBox.replaceChildren(series.root);
        retrieve.hidden = false;
        say('');
      },
      (e: unknown) => {
        say('');
        refuse(pacsProblem(e));
      },
    );
  };

  retrieve.addEventListener('click', () => {
    const s = current();
    if (!s || !study || !series) return;
    const picked = series.picked();
    if (!picked.mr) return refuse('Choose the MR cine series');
    const h = study;
    const abort = (busy = new AbortController());
    setBusy(true);
    bar.value = 0;
    say('Retrieving…');
    let held = '';
    retrievePicked({ ...s, signal: abort.signal }, h.studyInstanceUid, picked, (p) => {
      bar.value = p.fraction;
      held = `${p.held}${p.of !== null ? ` of ${p.of}` : ''} instances`;
      const role = { mr: 'MR', us: 'ultrasound', labels: 'SEG' }[p.role];
      say(`Retrieving ${role} series ${p.series.number ?? ''}: ${held}, ${kB(p.bytes)}`);
    })
      .then(async (files) => {
        busy = null;
        releaseHeld(
          s.url,
          Object.values(picked).filter((x) => !!x),
        );
        // A SEG is one object (the masks of every phase); a series of several is not one SEG.
        if (files.labels && files.labels.length !== 1)
          throw new Error(
            `The label series holds ${files.labels.length} instances: one DICOM SEG of the study's masks is imported. Choose “none” for Labels.`,
          );
        say('Retrieved; importing…');
        const running = startImport(
          {
            mr: files.mr!,
            mrDicomFolder: `series ${picked.mr!.number ?? picked.mr!.seriesInstanceUid}`,
            us: files.us ?? [],
            labels: files.labels ?? [],
            label: studyLabel(h),
          },
          (p) => {
            bar.value = p.fraction;
            say(`${p.step} — ${Math.round(p.fraction * 100)} % ${formatEta(p.etaSeconds)}`.trim());
          },
        );
        cancelImport = running.cancel;
        const pkg = await running.result;
        cancelImport = null;
        say(`Imported in ${pkg.seconds.toFixed(0)} s; opening…`);
        if (!(await opts.open(pkg)))
          say('Imported, but the package could not be opened (see Study above).');
        setBusy(false);
      })
      .catch((e: unknown) => {
        busy = null;
        cancelImport = null;
        setBusy(false);
        if (abort.signal.aborted)
          return say(
            `Retrieve cancelled${held ? ` with ${held} held` : ''}; Retrieve again fetches only what is missing.`,
          );
        if (e instanceof ImportCancelled) return say('Import cancelled; nothing was stored.');
        say('');
        refuse(
          e instanceof ImportFailure
            ? `Import failed at “${e.step}”${e.file ? ` (${e.file})` : ''}: ${e.problem}`
            : `${pacsProblem(e)}${e instanceof DicomWebError ? ' — Retrieve again fetches only what is missing.' : ''}`,
        );
      });
  });
  cancel.addEventListener('click', () => {
    busy?.abort();
    cancelImport?.();
  });
  return {
    root,
    /** The server the form names (Send Plan to PACS… sends there), or why there is none. */
    target: (): { server: DicomWebServer } | { problem: string } =>
      url.input.value.trim()
        ? target()
        : { problem: 'no PACS server: give its DICOMweb URL in Open from PACS' },
  };
}
