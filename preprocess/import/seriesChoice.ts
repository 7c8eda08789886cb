/**
 * Which series of a study become the MR cine, the ultrasound and the label map (issue 32):
 * one rule for the command line (`chooseSeries`: as given by `--series`, else the one MR and the
 * one US series, else a refusal with the study's list) and the app's series browser
 * (`preselectSeries`: the same pick, made where it is unambiguous, for the user to change).
 * Portable: the app's PACS section and nodeDicomweb.ts import it.
 */
import { DicomWebError, type SeriesHit } from './dicomweb.ts';

const line = (s: SeriesHit) =>
  `${s.seriesInstanceUid} (${s.modality || '?'}${s.number !== null ? `, series ${s.number}` : ''}${s.description ? ` “${s.description}”` : ''}, ${s.instances ?? '?'} instances)`;

/** The modalities the importer reads, by role (a label map comes as a segmentation). */
export const ROLE_MODALITIES = { mr: 'MR', us: 'US', labels: 'SEG' } as const;
export type SeriesRole = keyof typeof ROLE_MODALITIES;
/** The primary (anatomical) image's modalities: an MR cine or a CT (ctImport.ts). */
const PRIMARY = ['MR', 'CT'];

/** A role's series: for the primary image, MR and CT alike. */
const ofModality = (all: readonly SeriesHit[], m: string) =>
  all.filter((s) =>
    m === ROLE_MODALITIES.mr
      ? PRIMARY.includes(s.modality.toUpperCase())
      : s.modality.toUpperCase() === m,
  );

/**
 * Which series become the MR, the ultrasound and the labels; refuses with the study's list. A
 * segmentation (SEG) is taken only where `--series` names it: the command line never gives a
 * study masks it was not asked for (the series browser pre-chooses one, in view, for the user).
 */
export function chooseSeries(
  server: string,
  study: string,
  all: readonly SeriesHit[],
  wanted?: readonly string[],
): { mr: SeriesHit; us: SeriesHit | null; labels: SeriesHit | null } {
  const list = all.map(line).join('; ');
  const fail = (problem: string): never => {
    throw new DicomWebError(server, `study ${study}`, problem);
  };
  if (!all.length) fail('no such study on the server (its series search is empty)');
  const picked = wanted?.length
    ? wanted.map(
        (uid) =>
          all.find((s) => s.seriesInstanceUid === uid) ??
          fail(`series ${uid} is not in this study; its series: ${list}`),
      )
    : all;
  const roles = [...PRIMARY, ...Object.values(ROLE_MODALITIES)] as string[];
  if (wanted?.length)
    for (const s of picked)
      if (!roles.includes(s.modality.toUpperCase()))
        fail(
          `series ${s.seriesInstanceUid} is ${s.modality || 'of no modality'}: only an MR or CT cine, an ultrasound series and a segmentation (SEG) are imported`,
        );
  const mr = ofModality(picked, 'MR'),
    us = ofModality(picked, 'US'),
    labels = wanted?.length ? ofModality(picked, 'SEG') : [];
  const ask = (what: string) =>
    fail(
      `${what} — choose with --series <UID>[,<UID>…] (an MR or CT cine, and an ultrasound or a SEG): ${list}`,
    );
  if (!mr.length) ask('no MR or CT series');
  if (mr.length > 1) ask(`${mr.length} MR or CT series`);
  if (us.length > 1) ask(`${us.length} ultrasound series`);
  if (labels.length > 1) ask(`${labels.length} SEG series`);
  return { mr: mr[0]!, us: us[0] ?? null, labels: labels[0] ?? null };
}

/**
 * The series browser's first choice per role: the one series of that modality where there is
 * exactly one (as `chooseSeries` picks the MR and the ultrasound without `--series`; the one
 * SEG too, which the command line takes only when named), else none — several MR series are
 * the user's to choose, never a guess.
 */
export function preselectSeries(all: readonly SeriesHit[]): Record<SeriesRole, SeriesHit | null> {
  const one = (role: SeriesRole) => {
    const of = ofModality(all, ROLE_MODALITIES[role]);
    return of.length === 1 ? of[0]! : null;
  };
  return { mr: one('mr'), us: one('us'), labels: one('labels') };
}
