/**
 * Open from PACS's two tables (issue 32): the studies a search found (patient, date,
 * description, modalities, series count; a button per row shows its series) and the chosen
 * study's series (number, modality, frames, description) with a radio per role — the MR cine,
 * the ultrasound, the label series — pre-chosen as the command line would (`preselectSeries`).
 */
import {
  preselectSeries,
  type SeriesHit,
  type SeriesRole,
  type StudyHit,
} from '../import/pacsClient.ts';
import { el } from '../dom/dom.ts';

/** DICOM's YYYYMMDD as YYYY-MM-DD (else as it is). */
export const dicomDate = (d: string) =>
  /^\d{8}$/.test(d) ? `${d.slice(0, 4)}-${d.slice(4, 6)}-${d.slice(6)}` : d;
/** A DICOM person name (`DOE^JANE`) as people write it. */
export const personName = (n: string) => n.split('^').filter(Boolean).join(', ') || '(no name)';

const table = (caption: string, heads: string[], rows: HTMLTableRowElement[]) =>
  el(
    'table',
    { class: 'pacs-table' },
    el('caption', {}, caption),
    el('thead', {}, el('tr', {}, ...heads.map((h) => el('th', { scope: 'col' }, h)))),
    el('tbody', {}, ...rows),
  );

export function studyTable(hits: readonly StudyHit[], onPick: (h: StudyHit) => void) {
  return table(
    `Studies found (${hits.length})`,
    ['Patient', 'Date', 'Description', 'Modalities', 'Series', ''],
    hits.map((h) => {
      const show = el(
        'button',
        {
          type: 'button',
          'aria-label': `Series of ${personName(h.patientName)}, ${dicomDate(h.studyDate)}`,
        },
        'Series…',
      );
      show.addEventListener('click', () => onPick(h));
      return el(
        'tr',
        {},
        el(
          'th',
          { scope: 'row' },
          `${personName(h.patientName)}${h.patientId ? ` (${h.patientId})` : ''}`,
        ),
        el('td', {}, dicomDate(h.studyDate)),
        el('td', {}, h.description),
        el('td', {}, h.modalities.join(', ')),
        el('td', {}, h.series === null ? '?' : String(h.series)),
        el('td', {}, show),
      );
    }),
  );
}

const ROLES: { role: SeriesRole; label: string }[] = [
  { role: 'mr', label: 'MR cine' },
  { role: 'us', label: 'Ultrasound' },
  { role: 'labels', label: 'Labels' },
];

/** The series table and what its radios choose now. */
export function seriesTable(series: readonly SeriesHit[]): {
  root: HTMLTableElement;
  picked(): Partial<Record<SeriesRole, SeriesHit>>;
  setDisabled(d: boolean): void;
} {
  const first = preselectSeries(series);
  const inputs: { role: SeriesRole; input: HTMLInputElement; series: SeriesHit | null }[] = [];
  const radio = (role: SeriesRole, label: string, s: SeriesHit | null, what: string) => {
    const input = el('input', {
      type: 'radio',
      name: `pacs-${role}`,
      'aria-label': `${label}: ${what}`,
    });
    input.checked = s ? first[role] === s : !first[role];
    inputs.push({ role, input, series: s });
    return el('td', {}, input);
  };
  const rows = series.map((s) => {
    const what = `series ${s.number ?? '–'}${s.description ? ` “${s.description}”` : ''}`;
    return el(
      'tr',
      {},
      ...ROLES.map(({ role, label }) => radio(role, label, s, what)),
      el('th', { scope: 'row' }, s.number === null ? '–' : String(s.number)),
      el('td', {}, s.modality),
      el('td', {}, s.frames === null ? '?' : String(s.frames)),
      el('td', {}, s.description),
    );
  });
  // The ultrasound and the labels are optional: a row to choose none of them.
  const none = el(
    'tr',
    {},
    el('td', {}),
    radio('us', 'Ultrasound', null, 'none'),
    radio('labels', 'Labels', null, 'none'),
    el('th', { scope: 'row', colspan: '4' }, 'none'),
  );
  const root = table(
    `Series (${series.length})`,
    ['MR cine', 'Ultrasound', 'Labels', 'Number', 'Modality', 'Frames', 'Description'],
    [...rows, none],
  );
  return {
    root,
    picked: () =>
      Object.fromEntries(
        inputs.filter((i) => i.input.checked && i.series).map((i) => [i.role, i.series]),
      ),
    setDisabled: (d) => inputs.forEach((i) => (i.input.disabled = d)),
  };
}
