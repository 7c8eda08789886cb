/**
 * The smallest bytes the IPC contract takes as a DICOM Part 10 file (`pacs:store`): a 128-byte
 * preamble, then 'DICM' (PS3.10 §7.1), padded to `size`. Not a data set: the channels' argument
 * tests need only what the check looks at.
 */
export function part10(size = 256): Uint8Array {
  const b = new Uint8Array(size);
  b.set([0x44, 0x49, 0x43, 0x4d], 128);
  return b;
}
