/** The tests' DICOM writer is the product's (preprocess/dicomWriter.ts, `npm run pacs:demo`). */
export * from '../../preprocess/dicomWriter.ts';
