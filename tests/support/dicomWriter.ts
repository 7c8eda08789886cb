/** The tests' DICOM writer is the product's (preprocess/dicomWriter.ts, `npm run pacs:demo`). */
import { readFileSync, writeFileSync } from 'node:fs';
import { deflateRawSync } from 'node:zlib';
import { element, str } from '../../preprocess/dicomWriter.ts';

export * from '../../preprocess/dicomWriter.ts';

const DEFLATED_LE = '1.2.840.10008.1.2.1.99';
const LONG_VR = new Set(['OB', 'OW', 'OF', 'SQ', 'UT', 'UN']);

/**
 * A Part 10 file as a scanner may send it in a syntax our own reader leaves to GDCM: Deflated
 * Explicit VR Little Endian (PS3.5 A.5), the data set after the meta group raw-deflated. Its
 * tags and pixels are then read by GDCM, which itk-wasm runs on the file's path.
 */
export function writeDeflated(from: string, to: string): void {
  const b = readFileSync(from);
  // After the preamble and "DICM", (0002,0000) UL holds the length of the rest of the meta group.
  const metaEnd = 144 + b.readUInt32LE(140);
  const meta: Buffer[] = [];
  for (let at = 144; at < metaEnd;) {
    const long = LONG_VR.has(b.toString('latin1', at + 4, at + 6));
    const end = at + (long ? 12 + b.readUInt32LE(at + 8) : 8 + b.readUInt16LE(at + 6));
    const transferSyntax = b.readUInt16LE(at + 2) === 0x0010;
    meta.push(transferSyntax ? str(0x0002, 0x0010, 'UI', DEFLATED_LE) : b.subarray(at, end));
    at = end;
  }
  const group = Buffer.concat(meta);
  const length = Buffer.alloc(4);
  length.writeUInt32LE(group.length);
  writeFileSync(
    to,
    Buffer.concat([
      b.subarray(0, 132),
      element(0x0002, 0x0000, 'UL', length),
      group,
      deflateRawSync(b.subarray(metaEnd)),
    ]),
  );
}
