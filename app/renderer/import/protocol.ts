/** Messages between the page and the import worker. */

export interface NamedFile {
  name: string;
  file: File;
}

export interface ImportRequest {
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
  | {
      type: 'done';
      files: [string, Blob][];
      seconds: number;
      mrPhases: number;
      usPhases: number;
      /** The import log's warnings (files skipped, rates that disagree…). */
      warnings: string[];
    }
  | { type: 'failed'; step: string; file: string | null; problem: string };
