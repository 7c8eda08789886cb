/**
 * What the import pipeline (pipeline.ts) takes, reports as it goes and returns: types only,
 * re-exported by pipeline.ts for its callers (the command line, the workers, the benches).
 */
import type { Scanner } from '../../app/shared/study/schema.ts';
import type { GeometrySource } from './formats.ts';
import type { ImportFile } from './io.ts';
import type { BsplineSetting, RigidSetting } from './register.ts';

export interface ImportInput {
  /** A 3D/4D NIfTI, NRRD or MetaImage file (several 3D files: phases), or a DICOM series. */
  mr: ImportFile[];
  /** Set when `mr` is the files of a DICOM cine folder: the folder's name, for messages. */
  mrDicomFolder?: string;
  /** Which series of a DICOM folder holding several (1-based, as listed). */
  series?: number;
  /**
   * Which of a contradictory NIfTI header's geometries to trust (refused without it), for every
   * NIfTI input: the MR, the ultrasound and the label map.
   */
  geometry?: GeometrySource;
  /** The whole import's memory budget, bytes (default DEFAULT_MEMORY_BUDGET). */
  memoryBudgetBytes?: number;
  /** Ultrasound volumes: one 4D file or several 3D files (in phase order). */
  us?: ImportFile[];
  /** Ultrasound phase times (fractions of R-R); evenly spaced if absent. */
  usTimes?: number[];
  /**
   * End-diastolic label map on the MR grid (1 LA + aorta, 2 LV myocardium, 3 RA + RV), or a
   * DICOM SEG of the MR: every phase's masks, or the end-diastolic phase's (labels.ts).
   */
  labels?: ImportFile;
  heartRateBpm?: number;
  /**
   * The primary image's scanner (`--modality`): a DICOM series' own Modality (0008,0060) where
   * it is DICOM (a contradicting choice is refused), else MR unless given.
   */
  modality?: Scanner;
  /** Index of the end-diastolic MR phase (default 0). */
  edPhase?: number;
  /** Initial US → MR transform (row-major 4×4); identity by default. */
  usToMrInit?: number[];
  rigid?: RigidSetting;
  bspline?: BsplineSetting;
  label?: string;
  signal?: AbortSignal;
  onProgress?: (p: Progress) => void;
}

export interface Progress {
  step: string;
  /** Overall fraction done, 0–1 (steps weighted by their usual cost). */
  fraction: number;
}

export interface ImportReport {
  /** What the import log says that did not stop it (files skipped, rates that disagree…). */
  warnings: string[];
  mrPhases: number;
  usPhases: number;
  usToMr: number[][];
  seconds: Record<string, number>;
  rigidSecondsPerPhase: number;
}
