/** Where a study's files come from and go to; Node (fs) and browser (fetch) implement these. */
export interface StudySource {
  /** Human-readable location for messages (a directory or URL, never patient data). */
  readonly location: string;
  /**
   * Read a file relative to the package root. Must reject if the file is larger than
   * `maxBytes`, without reading all of it first.
   */
  read(path: string, maxBytes: number): Promise<Uint8Array>;
  /** Every file path in the package, if the source can list them (fs can, fetch cannot). */
  list?(): Promise<string[]>;
}

export interface StudySink {
  write(path: string, bytes: Uint8Array): Promise<void>;
  /** Make everything written visible at once (rename a temp dir); nothing half-written remains. */
  commit(): Promise<void>;
  abort(): Promise<void>;
}

/** Thrown by a source whose file exceeds the size it was asked for. */
export class TooLargeError extends Error {}
