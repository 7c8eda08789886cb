/**
 * The plan report's PDF (the one `npm run report` prints) as Encapsulated PDF Storage: the
 * bytes as they are in Encapsulated Document (padded to an even length as DICOM requires, the
 * true length in Encapsulated Document Length), referencing the source series where known.
 * Burned In Annotation is NO: the report names the study by its label and checksum, never the
 * patient (the patient module around it comes from the PACS). Pure.
 */
import type { NaturalDataset } from 'dcmjs';
import { commonModules, dicomDateTime, type ExportContext, type SeriesOf } from './dicomDataset.ts';

export const ENCAPSULATED_PDF = '1.2.840.10008.5.1.4.1.1.104.1';

export function buildEncapsulatedPdf(
  pdf: Uint8Array,
  ctx: ExportContext,
  series: SeriesOf,
  instanceUid: string,
): NaturalDataset {
  if (pdf.length < 5 || new TextDecoder().decode(pdf.subarray(0, 5)) !== '%PDF-')
    throw new Error('the report is not a PDF (it does not start with %PDF-)');
  const even = new Uint8Array(pdf.length + (pdf.length % 2));
  even.set(pdf);
  const { date, time } = dicomDateTime(ctx.now);
  const instances = ctx.source?.instances ?? [];
  return {
    ...commonModules(ctx, series, { classUid: ENCAPSULATED_PDF, instanceUid }),
    ConversionType: 'WSD',
    AcquisitionDateTime: `${date}${time}`,
    BurnedInAnnotation: 'NO',
    DocumentTitle: 'ASD closure plan',
    ConceptNameCodeSequence: [],
    MIMETypeOfEncapsulatedDocument: 'application/pdf',
    EncapsulatedDocument: [even.buffer],
    EncapsulatedDocumentLength: pdf.length,
    // The MR images the report was measured on (type 1C: where they are known).
    ...(instances.length
      ? {
          SourceInstanceSequence: instances.map((i) => ({
            ReferencedSOPClassUID: i.classUid,
            ReferencedSOPInstanceUID: i.instanceUid,
          })),
        }
      : {}),
    _vrMap: { EncapsulatedDocument: 'OB' },
  };
}
