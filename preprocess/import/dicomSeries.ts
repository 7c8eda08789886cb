/**
 * A DICOM folder's series (the series browser: `npm run import -- --list`, the app's picker):
 * each file's tags read once (by dicomParse.ts; through @itk-wasm/dicom where it cannot):
 * geometry, timing, the series' number and description, the UIDs of the package's source block,
 * no patient tag; grouped by SeriesInstanceUID. Files that are not DICOM and a DICOMDIR are skipped and counted; a file
 * with a DICOM preamble that cannot be read is damaged, and refused with what is wrong with it.
 */
import type { ImportFile, ItkBackend } from './io.ts';
import { isPart10, looksLikeDicom, nums, readDicomHeader, str, tag } from './dicomParse.ts';
import { ImportError } from './volume.ts';

export const TAGS = {
  position: '0020|0032',
  orientation: '0020|0037',
  pixelSpacing: '0028|0030',
  rows: '0028|0010',
  columns: '0028|0011',
  instance: '0020|0013',
  triggerTime: '0018|1060',
  heartRate: '0018|1088',
  nominalInterval: '0018|1062',
  modality: '0008|0060',
  sliceThickness: '0018|0050',
  series: '0020|000e',
  seriesNumber: '0020|0011',
  seriesDescription: '0008|103e',
  sopClass: '0008|0016',
  frames: '0028|0008',
  // The package's source block (dicomSource.ts): UIDs only, never a patient tag.
  study: '0020|000d',
  sopInstance: '0008|0018',
  frameOfReference: '0020|0052',
};
const MEDIA_DIRECTORY = '1.2.840.10008.1.3.10';

const BINARY_VRS = new Set(['US', 'UL', 'SS', 'SL', 'FL', 'FD']);
const TAG_NUMBERS = Object.values(TAGS).map((key) => {
  const [g, e] = key.split('|').map((x) => parseInt(x, 16)) as [number, number];
  return [key, tag(g, e)] as const;
});

/**
 * A file's TAGS by our own data-set reader (dicomParse.ts), as GDCM gives them (text values,
 * numbers of binary VRs as decimal strings, multiple values joined by "\\"): no wasm call per
 * file, which cost ~60–100 ms each (bench:pacs: 2,000 files took minutes). Null where the reader
 * cannot read the file (not DICOM, a retired syntax): GDCM is asked then, as before.
 */
async function ownTags(file: ImportFile): Promise<Map<string, string> | null> {
  const ds = await readDicomHeader(file).then(
    (h) => h.dataset,
    () => null,
  );
  if (!ds) return null;
  const tags = new Map<string, string>();
  for (const [key, t] of TAG_NUMBERS) {
    const e = ds.get(t);
    if (!e || e.items) continue;
    tags.set(key, BINARY_VRS.has(e.vr) ? nums(ds, t).join('\\') : (str(ds, t) ?? ''));
  }
  return tags;
}

/** One series of a folder (the series browser's row). */
export interface SeriesInfo {
  /** 1-based, in the order of the series numbers (then UIDs). */
  index: number;
  number: number | null;
  description: string;
  files: number;
}

/**
 * A folder's DICOM files by series: each file's tags read once; files that are not DICOM are
 * skipped and counted (a stray README or thumbnail does not sink the folder).
 */
export async function listDicomSeries(
  dir: string,
  all: readonly ImportFile[],
  itk: ItkBackend,
  onFile?: (done: number, total: number) => void,
): Promise<{
  series: (SeriesInfo & { tagged: { file: ImportFile; tags: Map<string, string> }[] })[];
  skipped: string[];
}> {
  const files = [...all].sort((a, b) => (a.name < b.name ? -1 : a.name > b.name ? 1 : 0));
  if (!files.length) throw new ImportError('read DICOM', dir, 'no files in the folder');
  if (files.length > 20_000)
    throw new ImportError('read DICOM', dir, `${files.length} files: too many`);
  const byUid = new Map<string, { file: ImportFile; tags: Map<string, string> }[]>();
  const skipped: string[] = [];
  for (const [i, file] of files.entries()) {
    let tags: Map<string, string> | null;
    try {
      // GDCM only for a file that may be DICOM and that our reader cannot read (a retired
      // syntax): a stray file costs no wasm call, nor the trace itk-wasm prints when GDCM fails.
      tags =
        (await ownTags(file)) ??
        ((await looksLikeDicom(file))
          ? new Map(await itk.readDicomTags(file, Object.values(TAGS)))
          : null);
    } catch {
      // A file that says it is DICOM (its preamble) but cannot be read is damaged, not stray:
      // refused with what is wrong with it. Anything else is skipped and counted.
      if (await isPart10(file))
        throw new ImportError(
          'read DICOM',
          file.name,
          await readDicomHeader(file).then(
            () => 'GDCM cannot read its tags (a damaged or unsupported DICOM file)',
            (e: unknown) => (e instanceof ImportError ? e.problem : String(e)),
          ),
        );
      tags = null;
    }
    // A DICOMDIR (the media's index) is not an image: skipped like a stray file.
    if (!tags || (tags.get(TAGS.sopClass) ?? '').trim().replace(/\0/g, '') === MEDIA_DIRECTORY) {
      skipped.push(file.name);
      onFile?.(i + 1, files.length * 2);
      continue;
    }
    {
      const uid = tags.get(TAGS.series)?.trim() || '(no series UID)';
      byUid.set(uid, [...(byUid.get(uid) ?? []), { file, tags }]);
    }
    onFile?.(i + 1, files.length * 2);
  }
  if (!byUid.size)
    throw new ImportError(
      'read DICOM',
      dir,
      `none of its ${files.length} files is a readable DICOM file (${skipped.slice(0, 3).join(', ')}${skipped.length > 3 ? ', …' : ''})`,
    );
  const series = [...byUid.entries()]
    .map(([uid, tagged]) => {
      const n = Number(tagged[0]!.tags.get(TAGS.seriesNumber));
      return {
        uid,
        number: Number.isFinite(n) ? n : null,
        description: (tagged[0]!.tags.get(TAGS.seriesDescription) ?? '').trim().slice(0, 64),
        files: tagged.length,
        tagged,
      };
    })
    .sort((a, b) => (a.number ?? 1e9) - (b.number ?? 1e9) || (a.uid < b.uid ? -1 : 1))
    .map(({ uid: _uid, ...s }, k) => ({ ...s, index: k + 1 }));
  return { series, skipped };
}

export const seriesLine = (s: SeriesInfo) =>
  `${s.index}: series ${s.number ?? '–'}${s.description ? ` “${s.description}”` : ''}, ${s.files} files`;
