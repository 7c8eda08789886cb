/** Messages between the page and the import worker. */
import type { ImportNeed } from '../../../preprocess/import/volume.ts';

export interface NamedFile {
  name: string;
  file: File;
}

/** List a picked DICOM folder's series (the Import section's series picker). */
export interface ListRequest {
  kind: 'list';
  pipelinesBase: string;
  folder: string;
  files: NamedFile[];
}

/** One series as the picker shows it (dicom.ts's SeriesInfo). */
export interface SeriesRow {
  index: number;
  number: number | null;
  description: string;
  files: number;
}

export interface ImportRequest {
  kind?: 'import';
  /** Absolute URL of the app's `pipelines/` folder. */
  pipelinesBase: string;
  /**
   * The picked files by name. Image headers (.nii, .nii.gz, .nrrd, .nhdr, .mha, .mhd) are the
   * volumes, in natural name order; other files are there as the data files headers name.
   */
  mr: NamedFile[];
  /** Set when `mr` is the files of a DICOM folder (its name): every file is a slice. */
  mrDicomFolder?: string;
  /** Which series of a folder of several (1-based, as the refusal lists them). */
  series?: number;
  /** Image files (headers and their data files), or 3D ultrasound DICOM files. */
  us: NamedFile[];
  labels: NamedFile[];
  heartRateBpm?: number;
  /** Ultrasound phase times (fractions of R-R); evenly spaced if absent. */
  usTimes?: number[];
  /** The end-diastolic MR phase (index; 0 if absent). */
  edPhase?: number;
  label: string;
}

export type WorkerMessage =
  | { type: 'ready' }
  | { type: 'progress'; step: string; fraction: number }
  | { type: 'series'; series: SeriesRow[]; skipped: number }
  | {
      type: 'done';
      files: [string, Blob][];
      seconds: number;
      mrPhases: number;
      usPhases: number;
      /** The import log's warnings (files skipped, rates that disagree…). */
      warnings: string[];
    }
  | {
      type: 'failed';
      step: string;
      file: string | null;
      problem: string;
      /** What the user can give for it to go through (the MR's heart rate: the panel asks). */
      need?: ImportNeed;
    };
