/**
 * The Import section (browser build; Electron has File ▸ Import): scanner files in — an MR DICOM
 * folder or NIfTI/NRRD/MetaImage files, optional ultrasound volumes and an end-diastolic label
 * map — through the importer in a Web Worker, with the step, a progress bar, an ETA and Cancel.
 * The package it makes is opened like a picked folder; a failure names the step and the file,
 * and the open study stays; one for want of the heart rate marks the field and says why there.
 */
import { controlBounds, HEART_RATE_BPM, isValid, PHASE_INDEX } from '../../shared/schema/fields.ts';
import type { PickedStudy } from '../study/folderSource.ts';
import {
  ImportCancelled,
  ImportFailure,
  listSeries,
  progressLine,
  startImport,
  type RunningImport,
} from '../import/importRunner.ts';
import { volumeCount } from '../import/picked.ts';
import type { NamedFile } from '../import/protocol.ts';
import { el, section } from '../dom/dom.ts';

const fileInput = (label: string, o: { folder?: boolean; multiple?: boolean } = {}) => {
  const input = el('input', { type: 'file', 'aria-label': label });
  if (o.folder) input.webkitdirectory = true;
  if (o.multiple) input.multiple = true;
  return input;
};

/** A picked folder's files keep their path inside it; loose files their name. */
const named = (list: FileList | null): NamedFile[] =>
  Array.from(list ?? [])
    .filter((f) => !f.name.startsWith('.'))
    .map((f) => ({
      name: (f.webkitRelativePath || f.name).split('/').slice(1).join('/') || f.name,
      file: f,
    }));

export function createImportPanel(opts: { open: (p: PickedStudy) => Promise<boolean> }) {
  const mrFolder = fileInput('MR DICOM folder', { folder: true });
  const mrFiles = fileInput('MR image files', { multiple: true });
  const usFiles = fileInput('Ultrasound files', { multiple: true });
  const labelFiles = fileInput('End-diastolic labels', { multiple: true });
  const bpm = el('input', {
    type: 'number',
    ...controlBounds(HEART_RATE_BPM),
    'data-field': 'import.heartRateBpm',
    placeholder: 'optional',
  });
  // Where the MR's files carry no heart rate the import is refused asking for one (the
  // importer's `need: 'heartRate'`): the field is marked and the reason shown beside it.
  const bpmProblem = el('output', { id: 'import-bpm-problem', 'aria-live': 'assertive' }, '');
  bpmProblem.hidden = true;
  bpm.setAttribute('aria-describedby', bpmProblem.id);
  const askRate = (message: string | null) => {
    bpmProblem.textContent = message ?? '';
    bpmProblem.hidden = message === null;
    if (message === null) bpm.removeAttribute('aria-invalid');
    else bpm.setAttribute('aria-invalid', 'true');
  };
  bpm.addEventListener('input', () => askRate(null));
  const usTimes = el('input', { type: 'text', placeholder: 'evenly spaced, e.g. 0, 0.07, 0.14' });
  const edPhase = el('input', {
    type: 'number',
    ...controlBounds(PHASE_INDEX),
    'data-field': 'import.edPhase',
    value: String(PHASE_INDEX.default),
  });
  const name = el('input', { type: 'text', value: 'Imported study', maxlength: '80' });
  // The picked folder's series, listed in a worker (tags only): shown when there are several.
  const series = el('select', { 'aria-label': 'DICOM series' });
  const seriesRow = el('label', {}, 'DICOM series', series);
  seriesRow.hidden = true;
  const seriesNote = el('p', { class: 'import-series', role: 'status' });
  const start = el('button', { type: 'button' }, 'Import');
  const cancel = el('button', { type: 'button' }, 'Cancel import');
  cancel.hidden = true;
  const bar = el('progress', { max: '1', value: '0', 'aria-label': 'Import progress' });
  bar.hidden = true;
  const status = el('p', { class: 'import-status', role: 'status' });
  const problem = el('p', { class: 'study-problem', role: 'alert' });
  problem.hidden = true;
  const root = section(
    'Import',
    el('label', {}, 'MR: DICOM cine folder', mrFolder),
    seriesRow,
    seriesNote,
    el('label', {}, 'or MR: NIfTI / NRRD / MetaImage (or DICOM) files', mrFiles),
    el('label', {}, 'Ultrasound volumes (optional; or 3D ultrasound DICOM)', usFiles),
    el(
      'label',
      {},
      'Labels (optional: an end-diastolic label map, 1 LA+Ao, 2 LV myo, 3 RA+RV, or a DICOM SEG)',
      labelFiles,
    ),
    el('label', {}, 'Ultrasound phase times (fractions of R-R, comma-separated)', usTimes),
    el('label', {}, 'End-diastolic MR phase (index)', edPhase),
    el('label', {}, 'Heart rate of the import (bpm; else from the files)', bpm),
    bpmProblem,
    el('label', {}, 'Study name', name),
    start,
    cancel,
    bar,
    status,
    problem,
  );
  // The two MR inputs exclude each other: the last one picked counts.
  let listing: ReturnType<typeof listSeries> | null = null;
  const clearSeries = () => {
    listing?.cancel();
    listing = null;
    series.replaceChildren();
    seriesRow.hidden = true;
    seriesNote.textContent = '';
  };
  mrFolder.addEventListener('change', () => {
    mrFiles.value = '';
    clearSeries();
    const files = named(mrFolder.files);
    if (!files.length) return;
    seriesNote.textContent = 'Reading the folder’s series…';
    const l = (listing = listSeries(folderName(), files));
    l.result.then(
      ({ series: rows, skipped }) => {
        if (listing !== l) return;
        listing = null;
        series.replaceChildren(
          ...rows.map((r) =>
            el(
              'option',
              { value: String(r.index) },
              `${r.index}: series ${r.number ?? '–'}${r.description ? ` “${r.description}”` : ''}, ${r.files} files`,
            ),
          ),
        );
        seriesRow.hidden = rows.length < 2;
        seriesNote.textContent =
          `${rows.length} series${rows.length > 1 ? ': choose one' : ''}` +
          (skipped ? ` (${skipped} file(s) skipped, not DICOM)` : '');
      },
      (e: Error) => {
        if (listing !== l || e instanceof ImportCancelled) return;
        listing = null;
        seriesNote.textContent =
          e instanceof ImportFailure ? `The folder cannot be listed: ${e.problem}` : e.message;
      },
    );
  });
  mrFiles.addEventListener('change', () => {
    mrFolder.value = '';
    clearSeries();
  });
  const folderName = () => mrFolder.files?.[0]?.webkitRelativePath.split('/')[0] || 'DICOM';

  let running: RunningImport | null = null;
  const idle = (busy: boolean) => {
    start.disabled = busy;
    cancel.hidden = !busy;
    bar.hidden = !busy;
    for (const i of [mrFolder, mrFiles, usFiles, labelFiles, usTimes, edPhase, bpm, name, series])
      i.disabled = busy;
  };
  const refuse = (message: string) => {
    problem.hidden = false;
    problem.textContent = message;
  };

  start.addEventListener('click', () => {
    problem.hidden = true;
    askRate(null);
    const dicom = (mrFolder.files?.length ?? 0) > 0;
    const mr = named(dicom ? mrFolder.files : mrFiles.files);
    const us = named(usFiles.files);
    const labels = named(labelFiles.files);
    if (!mr.length) return refuse('Pick the MR: a DICOM cine folder or image files');
    // MR files without an image header are DICOM (an Enhanced MR file, or a series' files).
    const dicomFiles = !dicom && !volumeCount(mr);
    // Ultrasound without an image header is taken for DICOM: the importer names what it is.
    // Labels: one label map, or one file without an image header (a DICOM SEG: the importer
    // names what it is).
    const seg = labels.length === 1 && !volumeCount(labels);
    if (labels.length && !seg && volumeCount(labels) !== 1)
      return refuse('Pick one label map (and its data file, for .mhd/.nhdr), or one DICOM SEG');
    const hr = bpm.value ? Number(bpm.value) : undefined;
    if (hr !== undefined && !isValid(HEART_RATE_BPM, hr)) {
      askRate(`${HEART_RATE_BPM.min} to ${HEART_RATE_BPM.max} bpm`);
      return refuse(`Heart rate: ${HEART_RATE_BPM.min} to ${HEART_RATE_BPM.max} bpm`);
    }
    const times = usTimes.value.trim()
      ? usTimes.value.split(',').map((t) => Number(t.trim()))
      : undefined;
    // The count against the volumes (a 4D file holds several) is the importer's to check.
    if (times?.some((t) => !(t >= 0 && t < 1)))
      return refuse('Ultrasound phase times: numbers in [0, 1), comma-separated');
    // The picker's choice where the folder holds several series (as listed, 1-based).
    const pick = dicom && !seriesRow.hidden && series.value ? Number(series.value) : undefined;
    const ed = Number(edPhase.value || 0);
    if (!Number.isInteger(ed) || ed < 0) return refuse('End-diastolic MR phase: an index from 0');
    const folder = dicom ? folderName() : dicomFiles ? (mr[0]?.name ?? 'DICOM') : undefined;
    idle(true);
    bar.value = 0;
    status.textContent = 'Starting…';
    running = startImport(
      {
        mr,
        ...(folder !== undefined ? { mrDicomFolder: folder } : {}),
        ...(pick !== undefined ? { series: pick } : {}),
        us,
        labels,
        ...(hr ? { heartRateBpm: hr } : {}),
        ...(times ? { usTimes: times } : {}),
        edPhase: ed,
        label: name.value.trim().slice(0, 80) || 'Imported study',
      },
      (p) => {
        bar.value = p.fraction;
        status.textContent = progressLine(p);
      },
    );
    running.result.then(
      async (pkg) => {
        running = null;
        status.textContent = `Imported in ${pkg.seconds.toFixed(0)} s; opening…${pkg.warnings.length ? ` Warnings: ${pkg.warnings.join(' · ')}` : ''}`;
        if (!(await opts.open(pkg)))
          status.textContent = 'Imported, but the package could not be opened (see Study above).';
        idle(false);
      },
      (e: Error) => {
        running = null;
        idle(false);
        if (e instanceof ImportCancelled)
          status.textContent = 'Import cancelled; nothing was stored.';
        else {
          status.textContent = '';
          if (e instanceof ImportFailure && e.need === 'heartRate') {
            askRate(e.problem);
            bpm.focus();
          }
          refuse(
            e instanceof ImportFailure
              ? `Import failed at “${e.step}”${e.file ? ` (${e.file})` : ''}: ${e.problem}`
              : `Import failed: ${e.message}`,
          );
        }
      },
    );
  });
  cancel.addEventListener('click', () => running?.cancel());
  return { root };
}
