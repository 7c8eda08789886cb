/**
 * The study package's manifest as types: grids, modalities (the primary grid's scanner and, for
 * CT, what its bytes measure), channels, registration, landmarks, source series, chunks.
 * schema.ts parses a manifest into these (and re-exports them); pure types, no code.
 */
import type { HuValues, Scanner } from '../schema/ctValues.ts';
import type { STUDY_FORMAT, STUDY_VERSION } from './schema.ts';

export type ChannelKind = 'intensity' | 'mask';
export type ModalityId = 'mr' | 'us';

export interface Grid {
  /** Voxels along i, j, k (i fastest in chunk bytes). */
  dims: [number, number, number];
  /** Millimetres per voxel along i, j, k; must equal the column norms of voxelToWorld. */
  spacing: [number, number, number];
  /** Row-major 4×4 affine from voxel index (i, j, k, 1) to the modality's world frame, in mm. */
  voxelToWorld: number[];
}

export interface Modality {
  grid: string;
  /** Phase times as fractions of the R-R interval, strictly increasing in [0, 1). */
  phaseTimes: number[];
  /**
   * The primary (anatomical) grid's scanner: 'MR' when absent. A CT study keeps its voxels in
   * the same channel and grid as an MR study's, with `values` saying what each byte measures.
   */
  scanner?: Scanner;
  /** The byte b of a voxel stands for offset + step · b in `unit` (CT: Hounsfield units). */
  values?: VoxelValues;
}

export type { Scanner };
/** What a CT grid's bytes measure (schema/ctValues.ts). */
export type VoxelValues = HuValues;

export interface Channel {
  id: string;
  kind: ChannelKind;
  modality: ModalityId;
  /** Anatomical structure for masks ('left-atrium+aorta', 'lv-myocardium', 'right-atrium+ventricle'). */
  structure?: string;
}

export interface Registration {
  /** 'none' = as acquired (unregistered); otherwise the method that produced usToMr. */
  method: string;
  /** US world → MR world, row-major 4×4; one matrix, or one per ultrasound phase. */
  usToMr: number[][];
}

export interface Landmark {
  name: string;
  /** MR world position, mm. */
  world: [number, number, number];
}

/**
 * One DICOM series an import read: its UIDs only — never a patient's name, ID, birth date or
 * accession number (the package travels to colleagues). The export (issue 32) writes the plan
 * into the MR series' study and references these instances.
 */
export interface SourceSeries {
  /** Which of the package's modalities the series became. */
  role: ModalityId;
  studyInstanceUid: string;
  seriesInstanceUid: string;
  frameOfReferenceUid?: string;
  /** Every instance read, sorted (order-free, so a folder and a PACS give the same list). */
  sopInstanceUids: string[];
}

/** Where a package came from: the DICOM series it was imported from (absent for other files). */
export interface StudySource {
  series: SourceSeries[];
}

export interface ChunkEntry {
  channel: string;
  phase: number;
  file: string;
  encoding: 'gzip';
  /** Size of the file as stored. */
  bytes: number;
  /** Size after decompression: dims product × 1 byte (uint8 voxels). */
  rawBytes: number;
  /** sha256 of the stored (compressed) file, lowercase hex. */
  sha256: string;
}

export interface Manifest {
  format: typeof STUDY_FORMAT;
  version: typeof STUDY_VERSION;
  /** Local display label; never a patient identifier. */
  label?: string;
  heartRateBpm: number;
  ecg?: { sampleRateHz: number; samplesMv: number[] };
  grids: Record<string, Grid>;
  modalities: Partial<Record<ModalityId, Modality>>;
  channels: Channel[];
  registration?: Registration;
  landmarks?: Landmark[];
  source?: StudySource;
  /** Ordered phase-major (every channel of phase 0 first) so the first image can appear early. */
  chunks: ChunkEntry[];
}
