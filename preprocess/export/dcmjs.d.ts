/**
 * The part of dcmjs (0.52, no types of its own) the export uses: naturalized data sets
 * (keywords to values) in and out of Part 10 bytes.
 */
declare module 'dcmjs' {
  /** A naturalized data set: attribute keywords to values; `_vrMap` names VRs dcmjs cannot infer. */
  export type NaturalDataset = { [keyword: string]: unknown };
  /** A denaturalized data set: tags ("0010,0010" without the comma) to `{ vr, Value }`. */
  export type TagDataset = { [tag: string]: { vr: string; Value: unknown[] } };
  export interface DicomDict {
    meta: TagDataset;
    dict: TagDataset;
    write(options?: { allowInvalidVRLength?: boolean }): ArrayBuffer;
  }
  export const data: {
    DicomDict: new (meta: TagDataset) => DicomDict;
    DicomMessage: { readFile(buffer: ArrayBuffer, options?: object): DicomDict };
    DicomMetaDictionary: {
      denaturalizeDataset(d: NaturalDataset): TagDataset;
      naturalizeDataset(d: TagDataset): NaturalDataset;
    };
  };
  export const log: { setLevel(level: 'trace' | 'debug' | 'info' | 'warn' | 'error'): void };
  const dcmjs: { data: typeof data; log: typeof log };
  export default dcmjs;
}
