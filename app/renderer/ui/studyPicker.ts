/**
 * The Study section: which study is open, and opening another — a folder picked or dropped
 * (browser build; Electron uses File ▸ Open Study) or a URL. A folder or URL is checked by the
 * study reader before anything changes; a bad one says why and the open study stays.
 */
import { openStudy } from '../../shared/study/reader.ts';
import { fetchSource } from '../study/fetchSource.ts';
import {
  filesSource,
  fromDrop,
  fromFileList,
  LOCAL_STUDY,
  savePicked,
  type PickedStudy,
} from '../study/folderSource.ts';
import { el, section } from '../dom/dom.ts';
import { createStudySharing } from './studySharing.ts';

export function createStudyPicker(opts: { desktop: boolean }) {
  const label = el('p', { class: 'study-label' }, '—');
  const problem = el('p', { class: 'study-problem', role: 'alert' });
  problem.hidden = true;
  const input = el('input', { type: 'file', 'aria-label': 'Study folder' });
  input.webkitdirectory = true;
  input.hidden = true;
  const pick = el('button', { type: 'button' }, 'Open folder…');
  pick.addEventListener('click', () => input.click());
  const url = el('input', { type: 'url', placeholder: 'https://…/study/' });
  const openUrl = el('button', { type: 'button' }, 'Open URL');
  const urlRow = el('label', {}, 'Study URL', url);
  const go = (study: string) => {
    const p = new URLSearchParams(location.search);
    p.set('study', study);
    location.search = p.toString(); // keeps the fragment (an invite) as it is
  };
  const sharing = createStudySharing({ go });
  const root = section(
    'Study',
    label,
    ...sharing.nodes,
    ...(opts.desktop ? [] : [pick, input, el('span', { class: 'hint' }, ' or drop a folder')]),
    urlRow,
    openUrl,
    problem,
  );

  const refuse = (message: string) => {
    problem.hidden = false;
    problem.textContent = message;
  };
  /** True once the page is on its way to the study; false (and why, shown) if it cannot be. */
  async function open(picked: PickedStudy): Promise<boolean> {
    problem.hidden = true;
    try {
      await openStudy(filesSource(picked)); // the manifest is valid: chunks are checked as they load
      await savePicked(picked);
      go(LOCAL_STUDY);
      return true;
    } catch (e) {
      refuse(`Cannot open ${picked.label}: ${(e as Error).message}`);
      return false;
    }
  }
  input.addEventListener('change', () => {
    if (input.files?.length) void open(fromFileList(input.files));
    input.value = '';
  });
  openUrl.addEventListener('click', () => {
    const v = url.value.trim();
    if (!v) return refuse('Enter the URL of a study package folder');
    let target: string;
    try {
      target = new URL(v, location.href).toString();
    } catch {
      return refuse(`Not a URL: ${v.slice(0, 80)}`);
    }
    // Checked before the page leaves: a mistyped URL says why and the open study stays.
    problem.hidden = true;
    openUrl.disabled = true;
    openStudy(fetchSource(target))
      .then(() => go(target))
      .catch((e: Error) => refuse(`Cannot open ${v.slice(0, 80)}: ${e.message}`))
      .finally(() => (openUrl.disabled = false));
  });
  if (!opts.desktop) {
    window.addEventListener('dragover', (e) => {
      if (e.dataTransfer?.types.includes('Files')) {
        e.preventDefault();
        document.body.classList.add('dropping');
      }
    });
    window.addEventListener('dragleave', () => document.body.classList.remove('dropping'));
    window.addEventListener('drop', (e) => {
      e.preventDefault();
      document.body.classList.remove('dropping');
      if (!e.dataTransfer) return;
      fromDrop(e.dataTransfer.items).then(open, (err: Error) => refuse(err.message));
    });
  }
  return {
    root,
    /** The study's identity, the session's offer and transfer, the kept studies. */
    sharing,
    /** Check, keep and open a package given as files (a picked folder, an import's result). */
    open,
    show(text: string) {
      label.textContent = text;
    },
  };
}
