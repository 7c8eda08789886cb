/**
 * The Open from PACS section (issue 32), in the browser build and the desktop app alike, over the
 * page's PACS access chosen once at start (import/pacsAccess.ts): a DICOMweb server (browser: on
 * this page's origin, the `--pacs` forward by default where the app's server has one; desktop:
 * any absolute http(s) URL, which main calls), its credentials (pacsCredentialsForm.ts: this
 * tab's sessionStorage in the browser; main's OS keychain or this session in the desktop, never
 * kept by the page), a search of studies, the chosen study's series with the MR cine,
 * ultrasound and labels pre-chosen, then Retrieve: a progress bar, Cancel, and a Retrieve after
 * a break or a Cancel that fetches only what is missing. Browser: the instances go to the same
 * importer a picked DICOM folder goes to, in a Web Worker (a label series, one DICOM SEG, as the
 * study's labels), and the package opens as an import's does; desktop: main imports them on its
 * thread into a folder the user picks, and the window reopens with the package. The server and
 * credentials this form names are where the Closure plan's Send Plan to PACS… sends (`target`).
 */
import type { PickedStudy } from '../study/folderSource.ts';
import { pacsAccess, type PacsDestination } from '../import/pacsAccess.ts';
import { pacsProblem, type StudyHit } from '../import/pacsClient.ts';
import { el, section } from '../dom/dom.ts';
import { createCredentialsForm, textField as text } from './pacsCredentialsForm.ts';
import { dicomDate, seriesTable, studyTable } from './pacsTables.ts';

/** The package's label: the study's description and date, never the patient (it travels). */
const studyLabel = (h: StudyHit) =>
  [h.description || 'Study from PACS', h.studyDate ? dicomDate(h.studyDate) : '']
    .join(' ')
    .trim()
    .slice(0, 80);

export function createPacsPanel(opts: { open: (p: PickedStudy) => Promise<boolean> }) {
  const access = pacsAccess(opts);
  const url = text('Server (DICOMweb base URL)', { placeholder: access.placeholder });
  const credentials = createCredentialsForm(access, url.input);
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
    ...credentials.roots,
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

  url.input.addEventListener('change', credentials.serverChanged);
  void access.defaultServer().then((s) => {
    if (s && !url.input.value) {
      url.input.value = s;
      credentials.serverChanged();
    }
  });

  const say = (s: string) => ((status.textContent = s), (problem.hidden = true));
  const refuse = (s: string) => {
    problem.hidden = false;
    problem.textContent = s;
  };
  /** The server as the form names it, or why it cannot be called. */
  const serverOf = () => access.serverUrl(url.input.value || '');
  /** The server as the form gives it, its credentials handed over first; null: refused. */
  const current = async (): Promise<string | null> => {
    const u = serverOf();
    if ('problem' in u) return (refuse(u.problem), null);
    try {
      await credentials.commit(u.url);
    } catch (e) {
      return (refuse(pacsProblem(e)), null);
    }
    return u.url;
  };

  let series: ReturnType<typeof seriesTable> | null = null;
  const setBusy = (on: boolean) => {
    for (const i of [search, retrieve, url.input, ...credentials.fields]) i.disabled = on;
    series?.setDisabled(on);
    cancel.hidden = !on;
    bar.hidden = !on;
  };

  search.addEventListener('click', async () => {
    problem.hidden = true;
    const s = await current();
    if (!s) return;
    seriesBox.replaceChildren();
    retrieve.hidden = true;
    say('Searching…');
    access
      .search(s, {
        patientName: name.input.value.trim(),
        patientId: id.input.value.trim(),
        studyDate: date.input.value.trim().replace(/(\d{4})-(\d{2})-(\d{2})/g, '$1$2$3'),
        modality: modality.input.value.trim().toUpperCase(),
        description: description.input.value.trim(),
        limit: 100,
      })
      .then(
        (hits) => {
          say(hits.length ? '' : 'No study matches.');
          studies.replaceChildren(studyTable(hits, (h) => void showSeries(h)));
        },
        (e: unknown) => {
          say('');
          refuse(pacsProblem(e));
        },
      );
  });

  let study: StudyHit | null = null;
  const showSeries = async (h: StudyHit) => {
    const s = await current();
    if (!s) return;
    study = h;
    say('Listing the series…');
    seriesBox.replaceChildren();
    retrieve.hidden = true;
    access.series(s, h.studyInstanceUid).then(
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

  retrieve.addEventListener('click', async () => {
    if (!study || !series) return;
    const h = study;
    const picked = series.picked();
    if (!picked.mr) return refuse('Choose the MR cine series');
    const s = await current();
    if (!s) return;
    setBusy(true);
    bar.value = 0;
    say('Retrieving…');
    const end = await access.open(s, h.studyInstanceUid, picked, studyLabel(h), (text, f) => {
      bar.value = f;
      say(text);
    });
    setBusy(false);
    if ('refuse' in end) {
      say('');
      refuse(end.refuse);
    } else say(end.say);
  });
  cancel.addEventListener('click', () => access.cancel());

  /** Where Send Plan to PACS… sends: the form's server, its credentials handed over first. */
  const destination = (u: string): PacsDestination => {
    const d = access.destination(u);
    const ready = async () => {
      if (!(await current())) throw new Error(problem.textContent || 'no PACS server');
    };
    return {
      name: d.name,
      readSource: async (st, se) => (await ready(), d.readSource(st, se)),
      store: async (st, files) => (await ready(), d.store(st, files)),
    };
  };
  return {
    root,
    /** The server the form names (Send Plan to PACS… sends there), or why there is none. */
    target(): { destination: PacsDestination } | { problem: string } {
      if (!url.input.value.trim())
        return { problem: 'no PACS server: give its DICOMweb URL in Open from PACS' };
      const u = serverOf();
      return 'problem' in u ? u : { destination: destination(u.url) };
    },
  };
}
