/**
 * The series a study's import starts from (preprocess/import/seriesChoice.ts): the app's series
 * browser pre-chooses what the command line would choose without `--series` — the one series of
 * each modality — and chooses nothing where there are several, which the command line refuses.
 */
import { describe, expect, it } from 'vitest';
import type { SeriesHit } from '../../preprocess/import/dicomweb.ts';
import { chooseSeries, preselectSeries } from '../../preprocess/import/seriesChoice.ts';

const hit = (uid: string, modality: string, number: number): SeriesHit => ({
  seriesInstanceUid: uid,
  modality,
  number,
  description: '',
  instances: 10,
  frames: 10,
});

describe('series choice', () => {
  it('pre-chooses the one MR, US and SEG series, as chooseSeries picks MR and US', () => {
    const all = [
      hit('1.1', 'MR', 1),
      hit('1.2', 'US', 2),
      hit('1.3', 'SEG', 3),
      hit('1.4', 'SR', 4),
    ];
    const first = preselectSeries(all);
    expect(first).toEqual({ mr: all[0], us: all[1], labels: all[2] });
    expect(chooseSeries('pacs', 'study', all)).toEqual({ mr: all[0], us: all[1], labels: null });
  });

  it('takes a SEG series only where --series names it; other modalities are refused by name', () => {
    const all = [hit('1.1', 'MR', 1), hit('1.3', 'SEG', 3), hit('1.4', 'SR', 4)];
    expect(chooseSeries('pacs', 'study', all, ['1.1', '1.3'])).toEqual({
      mr: all[0],
      us: null,
      labels: all[1],
    });
    expect(() => chooseSeries('pacs', 'study', all, ['1.1', '1.4'])).toThrow(
      /series 1\.4 is SR: only an MR or CT cine, an ultrasound series and a segmentation \(SEG\) are imported/,
    );
  });

  it('chooses none where several would be a guess; the command line refuses with the list', () => {
    const all = [hit('1.1', 'MR', 1), hit('1.2', 'MR', 2), hit('1.3', 'US', 3)];
    expect(preselectSeries(all)).toEqual({ mr: null, us: all[2], labels: null });
    expect(() => chooseSeries('pacs', 'study', all)).toThrow(
      /^pacs: study study: 2 MR or CT series — choose with --series/,
    );
    expect(preselectSeries([])).toEqual({ mr: null, us: null, labels: null });
  });

  it('takes a CT as the primary image as it takes an MR cine', () => {
    const all = [hit('1.1', 'CT', 1), hit('1.3', 'US', 3)];
    expect(preselectSeries(all)).toEqual({ mr: all[0], us: all[1], labels: null });
    expect(chooseSeries('pacs', 'study', all)).toEqual({ mr: all[0], us: all[1], labels: null });
    expect(() => chooseSeries('pacs', 'study', [hit('1.1', 'CT', 1), hit('1.2', 'MR', 2)])).toThrow(
      /2 MR or CT series/,
    );
  });
});
