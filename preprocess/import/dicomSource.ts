/**
 * The package's `source` block (docs/study-format.md): the UIDs of the DICOM series an import
 * read — study, series, frame of reference, every SOP instance — and nothing of the patient.
 * Filled from the tags the readers already read (classic files through GDCM's tag reader,
 * ultrasound and multi-frame files through dicomParse.ts), so a folder and the same series
 * retrieved over DICOMweb give the same block.
 */
import { str, tag, type DicomDataset } from './dicomParse.ts';
import {
  DICOM_UID,
  MAX_SOURCE_INSTANCES,
  MAX_UID_LENGTH,
  type ModalityId,
  type SourceSeries,
} from '../../app/shared/study/schema.ts';

/** One instance's UIDs as read (trailing padding already removed or not). */
export interface InstanceUids {
  study?: string;
  series?: string;
  sop?: string;
  frameOfReference?: string;
}

const clean = (v: string | undefined) => (v ?? '').replace(/\0/g, '').trim();
const isUid = (v: string) => v.length <= MAX_UID_LENGTH && DICOM_UID.test(v);

/**
 * The series the instances belong to, or null (with a warning) when their UIDs cannot be kept:
 * missing or malformed UIDs, instances of several studies or series. A source the package
 * cannot name is left out rather than sinking the import: the voxels are still right.
 */
export function sourceSeries(
  role: ModalityId,
  instances: readonly InstanceUids[],
  warnings: string[],
): SourceSeries | null {
  const leave = (why: string) => {
    warnings.push(
      `the ${role.toUpperCase()} series' DICOM UIDs are not kept in the package: ${why}`,
    );
    return null;
  };
  if (!instances.length) return null;
  if (instances.length > MAX_SOURCE_INSTANCES)
    return leave(`${instances.length} instances, over the cap of ${MAX_SOURCE_INSTANCES}`);
  const one = (key: keyof InstanceUids, name: string, required: boolean) => {
    const values = new Set(instances.map((i) => clean(i[key])));
    if (values.size > 1) return { bad: `its instances name ${values.size} different ${name}s` };
    const [v] = values as Set<string>;
    if (!v) return required ? { bad: `${name} is missing` } : { value: undefined };
    if (!isUid(v)) return { bad: `${name} "${v.slice(0, 80)}" is not a DICOM UID` };
    return { value: v };
  };
  const study = one('study', 'StudyInstanceUID', true);
  const series = one('series', 'SeriesInstanceUID', true);
  for (const x of [study, series]) if ('bad' in x) return leave(x.bad!);
  // A frame of reference per instance (Sunnybrook's anonymizer gave each file its own) names
  // no common space: the series is kept without one, and the log says so.
  let frame = one('frameOfReference', 'FrameOfReferenceUID', false);
  if ('bad' in frame) {
    warnings.push(
      `the ${role.toUpperCase()} series' FrameOfReferenceUID is not kept: ${frame.bad}`,
    );
    frame = { value: undefined };
  }
  const sops = instances.map((i) => clean(i.sop));
  const badSop = sops.find((s) => !isUid(s));
  if (badSop !== undefined)
    return leave(
      badSop
        ? `SOPInstanceUID "${badSop.slice(0, 80)}" is not a DICOM UID`
        : 'an instance has no SOPInstanceUID',
    );
  if (new Set(sops).size !== sops.length) return leave('an SOPInstanceUID is used twice');
  return {
    role,
    studyInstanceUid: study.value!,
    seriesInstanceUid: series.value!,
    ...(frame.value ? { frameOfReferenceUid: frame.value } : {}),
    sopInstanceUids: sops.sort(),
  };
}

/** The UIDs of a data set read by dicomParse.ts (ultrasound and multi-frame files). */
export const datasetUids = (ds: DicomDataset): InstanceUids => ({
  study: str(ds, tag(0x0020, 0x000d)),
  series: str(ds, tag(0x0020, 0x000e)),
  sop: str(ds, tag(0x0008, 0x0018)),
  frameOfReference: str(ds, tag(0x0020, 0x0052)),
});
