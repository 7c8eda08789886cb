/**
 * npm run import -- --mr <DICOM folder | file | 3D/4D file[,file…]>
 *   [--us <4D file | folder | a,b,… | 3D/4D ultrasound DICOM file or folder>]
 *   [--us-times t0,t1,…] [--labels <ED label map | DICOM SEG>] --out <dir> [--bpm N] [--ed K]
 *   [--setting quick|default|balanced|fine|…] [--label TEXT] [--series N] [--memory-gb G]
 *   [--geometry sform|qform|pixdim]   (which of a contradictory NIfTI header's geometries to trust)
 *   [--modality mr|ct]   (the primary image's scanner where its files do not say: NIfTI, NRRD,
 *                         MetaImage; a DICOM series' own Modality is read)
 *   [--us-init <file>]   (the ultrasound → MR starting alignment, 4×4 row-major; without it the
 *                         importer finds one: usInit.ts)
 * npm run import -- --list <DICOM folder>   (the folder's series, numbered for --series)
 * npm run import -- --dicomweb <base URL> …   (from a PACS: importDicomweb.ts)
 * Reads, validates, registers and segments, then writes a study package; a progress bar with
 * the step and an ETA goes to stderr. Exit 1 with the step and file that failed; nothing is left
 * at --out then.
 */
import { readdirSync, readFileSync, statSync } from 'node:fs';
import { basename, join } from 'node:path';
import { listDicomSeries } from '../import/dicomSeries.ts';
import { GEOMETRY_SOURCES, type GeometrySource } from '../import/formats.ts';
import { folderFiles, nodeBackend } from '../import/nodeIo.ts';
import { runImport } from '../import/nodeImport.ts';
import { RIGID_SETTINGS } from '../import/register.ts';
import { parseUsInit } from '../import/usInitFile.ts';
import { ImportError } from '../import/volume.ts';
import { DicomWebError } from '../import/dicomweb.ts';
import type { DicomWebImportReport } from '../import/nodeDicomweb.ts';
import { fail, parseFlags } from './args.ts';
import { dicomWebImport, listDicomWeb } from './importDicomweb.ts';
import { progressBar } from './progress.ts';

const { flags } = parseFlags(process.argv.slice(2));
const fromPacs = flags.has('dicomweb');
if (fromPacs && !flags.has('out')) await listDicomWeb(flags);
const list = (v: string | undefined) => {
  if (!v) return [];
  if (statSync(v, { throwIfNoEntry: false })?.isDirectory()) {
    const inside = readdirSync(v).filter((f) => /\.(nii(\.gz)?|nrrd|nhdr|mha|mhd|dcm)$/i.test(f));
    // A folder of volumes (one per phase), or a DICOM folder handed over whole.
    return inside.some((f) => /\.dcm$/i.test(f)) || !inside.length
      ? [v]
      : inside.sort().map((f) => join(v, f));
  }
  return v.split(',');
};
if (flags.has('list') && !fromPacs) {
  const dir = flags.get('list')!;
  try {
    const { series, skipped } = await listDicomSeries(
      basename(dir),
      await folderFiles(dir),
      nodeBackend,
    );
    for (const x of series)
      process.stdout.write(
        `${x.index}\tseries ${x.number ?? '–'}\t${x.files} files\t${x.description}\n`,
      );
    if (skipped.length) process.stdout.write(`(${skipped.length} file(s) skipped: not DICOM)\n`);
    process.exit(0);
  } catch (e) {
    if (e instanceof ImportError) fail(`${e.file ?? dir}: ${e.problem}`);
    throw e;
  }
}
/** --us-init <file>: the ultrasound → MR starting alignment (usInitFile.ts parseUsInit). */
function usInitFlag(path: string): number[] {
  let text: string;
  try {
    text = readFileSync(path, 'utf8');
  } catch (e) {
    fail(`--us-init ${path}: cannot be read (${(e as Error).message})`);
  }
  try {
    return parseUsInit(text);
  } catch (e) {
    fail(`--us-init ${path}: ${(e as Error).message}`);
  }
}
function geometrySource(v: string): GeometrySource {
  if (!(GEOMETRY_SOURCES as readonly string[]).includes(v))
    fail(`--geometry: one of ${GEOMETRY_SOURCES.join(', ')}`);
  return v as GeometrySource;
}
const out = flags.get('out');
const mr = list(flags.get('mr'));
if (!out || (!mr.length && !fromPacs))
  fail('usage: npm run import -- --mr <DICOM folder | file> [--us …] [--labels …] --out <dir>');
const setting = flags.get('setting');
const rigid = setting ? RIGID_SETTINGS.find((s) => s.name === setting) : undefined;
if (setting && !rigid) fail(`--setting: one of ${RIGID_SETTINGS.map((s) => s.name).join(', ')}`);
const num = (name: string) => (flags.has(name) ? Number(flags.get(name)) : undefined);

const t0 = performance.now();
const bar = progressBar();
try {
  const common = {
    labels: flags.get('labels'),
    out: out!,
    heartRateBpm: num('bpm'),
    edPhase: num('ed'),
    rigid,
    label: flags.get('label'),
    ...(flags.has('memory-gb') && { memoryBudgetBytes: num('memory-gb')! * 1024 ** 3 }),
    ...(flags.has('us-init') && { usToMrInit: usInitFlag(flags.get('us-init')!) }),
    ...(flags.has('modality') && { modality: modalityFlag(flags.get('modality')!) }),
    onProgress: (p: { step: string; fraction: number }) => bar(p.step, p.fraction),
  };
  const r = fromPacs
    ? await dicomWebImport(flags, common)
    : await runImport({
        ...common,
        mr,
        us: list(flags.get('us')),
        usTimes: flags.get('us-times')?.split(',').map(Number),
        series: num('series'),
        ...(flags.has('geometry') && { geometry: geometrySource(flags.get('geometry')!) }),
      });
  process.stderr.write('\n');
  const retrieved = 'retrieved' in r ? (r as DicomWebImportReport).retrieved : [];
  for (const x of retrieved.filter((x) => x.resumedFrom))
    process.stderr.write(
      `resumed: ${x.resumedFrom} of ${x.series.instances ?? '?'} instances of series ${x.series.seriesInstanceUid} were kept from an earlier try\n`,
    );
  for (const w of r.warnings) process.stderr.write(`warning: ${w}\n`);
  process.stdout.write(
    `wrote ${out}: ${r.mrPhases} MR phases, ${r.usPhases} ultrasound phases` +
      (r.usPhases ? `, rigid registration ${r.rigidSecondsPerPhase.toFixed(2)} s per phase` : '') +
      ` (${((performance.now() - t0) / 1000).toFixed(1)} s)\n`,
  );
} catch (e) {
  process.stderr.write('\n');
  if (e instanceof ImportError)
    fail(`import failed at "${e.step}"${e.file ? ` in ${e.file}` : ''}: ${e.problem}`);
  if (e instanceof DicomWebError) fail(e.message);
  fail((e as Error).stack ?? String(e));
}

function modalityFlag(v: string): 'MR' | 'CT' {
  const m = v.trim().toUpperCase();
  if (m !== 'MR' && m !== 'CT') fail(`--modality: mr or ct (got ${JSON.stringify(v)})`);
  return m as 'MR' | 'CT';
}
