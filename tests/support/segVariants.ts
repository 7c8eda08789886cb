/**
 * Variants of an exported SEG for the round-trip test (tests/node/dicomRoundTrip.test.ts): the
 * file read by dcmjs, one thing changed, written back — another study or frame of reference, a
 * frame moved off the MR grid, a segment's type recoded, and the FRACTIONAL form
 * of the same frames (each frame's voxels the package's soft mask values, 8 bits).
 */
import dcmjs, { type NaturalDataset } from 'dcmjs';
import { encodePart10 } from '../../preprocess/export/dicomDataset.ts';
import { readSegmentation } from '../../preprocess/import/dicomSeg.ts';
import type { Study } from '../../app/shared/study/reader.ts';
import { MASK_CHANNELS } from '../../app/shared/schema/channels.ts';

type Seq = NaturalDataset[];

/** A Part 10 file read back by dcmjs, naturalized. */
export function readDicom(bytes: Uint8Array): NaturalDataset {
  const { DicomMessage, DicomMetaDictionary } = dcmjs.data;
  const b = bytes.buffer.slice(bytes.byteOffset, bytes.byteOffset + bytes.byteLength);
  return DicomMetaDictionary.naturalizeDataset(DicomMessage.readFile(b as ArrayBuffer).dict);
}

/** A SEG's bytes read by the importer's reader (dicomSeg.ts). */
export const segOf = (bytes: Uint8Array, name = 'seg.dcm') =>
  readSegmentation({ name, blob: new Blob([bytes as Uint8Array<ArrayBuffer>]) });

/** The SEG with `edit` applied to its naturalized data set. */
export function editSeg(bytes: Uint8Array, edit: (ds: NaturalDataset) => void): Uint8Array {
  const ds = readDicom(bytes);
  edit(ds);
  return encodePart10({ ...ds, _vrMap: { PixelData: 'OB' } });
}

/** Frame `i`'s Image Position (Patient) moved by `mm` along x. */
export const moveFrame = (i: number, mm: number) => (ds: NaturalDataset) => {
  const f = (ds.PerFrameFunctionalGroupsSequence as Seq)[i]!;
  const pos = (f.PlanePositionSequence as Seq)[0]!;
  const p = (pos.ImagePositionPatient as number[]).map(Number);
  pos.ImagePositionPatient = [p[0]! + mm, p[1]!, p[2]!].map(String);
};

/** Segment `n`'s Segmented Property Type replaced by `code` (value, scheme, meaning). */
export const segmentType =
  (n: number, [value, scheme, meaning]: [string, string, string]) =>
  (ds: NaturalDataset) => {
    const s = (ds.SegmentSequence as Seq)[n - 1]!;
    s.SegmentedPropertyTypeCodeSequence = [
      { CodeValue: value, CodingSchemeDesignator: scheme, CodeMeaning: meaning },
    ];
  };

/**
 * The FRACTIONAL form of a BINARY SEG of `study`: the same frames, each holding the study's soft
 * mask values of its (segment, phase, slice); and those values, `[channel][phase]`, where the
 * SEG has a frame (0 elsewhere), as the importer must give them back.
 */
export async function fractionalSeg(study: Study, binary: Uint8Array) {
  const [nx, ny, nz] = study.manifest.grids.mr!.dims;
  const per = nx * ny;
  const seg = await segOf(binary);
  const values = new Uint8Array(seg.frames.length * per);
  const phases = study.manifest.modalities.mr!.phaseTimes.length;
  const expected = MASK_CHANNELS.map(() =>
    Array.from({ length: phases }, () => new Uint8Array(per * nz)),
  );
  for (const [i, f] of seg.frames.entries()) {
    const [s, p1, k1] = f.dimensionValues as [number, number, number];
    const soft = await study.loadChunk(MASK_CHANNELS[s - 1]!.id, p1 - 1);
    const slice = soft.subarray((k1 - 1) * per, k1 * per);
    values.set(slice, i * per);
    expected[s - 1]![p1 - 1]!.set(slice, (k1 - 1) * per);
  }
  const bytes = editSeg(binary, (ds) => {
    Object.assign(ds, {
      SegmentationType: 'FRACTIONAL',
      SegmentationFractionalType: 'PROBABILITY',
      MaximumFractionalValue: 255,
      BitsAllocated: 8,
      BitsStored: 8,
      HighBit: 7,
      PixelData: [values.buffer],
    });
  });
  return { bytes, expected };
}
