/**
 * npm run bench:pacs: the study from a PACS and the plan back to it (issue 32), on this machine.
 *
 * - retrieve: the demo phantom's MR written as the DICOM cine a scanner would send
 *   (preprocess/studyCine.ts, as `npm run pacs:demo` seeds it) and, where present, the
 *   Sunnybrook cine, each seeded into Debian's Orthanc on loopback (scripts/orthanc.ts) and
 *   imported two ways in the same run, interleaved round by round: from its files on disk
 *   (`runImport`, the folder) and from the PACS (`importFromDicomWeb`: QIDO-RS series search,
 *   WADO-RS retrieve into its resumable store on disk, handed to the same importer from memory
 *   with each header parsed as it arrived — nodeInstanceStore.ts). Per series: instances,
 *   bytes, seconds (retrieve + import to a package), retrieveSeconds (from the call to the last
 *   instance written, by the import's own progress callbacks), firstImageSeconds (from the call
 *   to the first whole instance), and retrieveOverLocal = median PACS seconds / median local
 *   seconds (target ≤ 1.3).
 * - export: the demo phantom's plan (the planner in Node, tests/support/planInput.ts) as SR,
 *   SEG and Encapsulated PDF written to a folder (preprocess/export/nodeExport.ts): bytes of
 *   each and the seconds of building, encoding and writing the three objects in Node. The PDF
 *   is Chromium's print of the report's HTML (`reportHtml`, the page's own function), timed
 *   apart: the CLI prints it the same way, after the app in headless Chromium has made the
 *   input (and the device views, which this input has none of).
 *
 * Writes docs/bench/pacs.{json,md} and the README block.
 *   --small            the small phantom (4 phases, 200 files) instead of the demo's 2,000
 *   --phantom-rounds N rounds of the phantom (default 5)
 *   --rounds N         rounds of Sunnybrook (default 5)
 */
import {
  cpSync,
  existsSync,
  mkdtempSync,
  readFileSync,
  rmSync,
  statSync,
  writeFileSync,
} from 'node:fs';
import { tmpdir } from 'node:os';
import { join } from 'node:path';
import { reportHtml } from '../../app/shared/plan/report.ts';
import { openStudy } from '../../app/shared/study/reader.ts';
import { parseFlags } from '../../app/shared/cliFlags.ts';
import { dirSource } from '../../preprocess/studyFs.ts';
import { SMALL_PHANTOM } from '../../preprocess/import/exportPhantom.ts';
import { searchStudies, type DicomWebServer } from '../../preprocess/import/dicomweb.ts';
import { importFromDicomWeb } from '../../preprocess/import/nodeDicomweb.ts';
import { runImport } from '../../preprocess/import/nodeImport.ts';
import { exportContext } from '../../preprocess/export/exportPlan.ts';
import { exportPlan } from '../../preprocess/export/nodeExport.ts';
import { writeStudyCine } from '../../preprocess/studyCine.ts';
import { PHANTOM_MR } from '../../scripts/pacsSeed.ts';
import { ensureDemoStudy, ensurePhantomStudy } from '../../scripts/demoStudy.ts';
import { dicomFiles, orthancMissing, startOrthanc } from '../../scripts/orthanc.ts';
import { launchChromium } from '../support/browser.ts';
import { planReportInput } from '../support/planInput.ts';
import {
  environment,
  interleaved,
  publishReport,
  showSpread,
  spread,
  table,
  targetsLine,
  writeBenchJson,
} from './benchSupport.ts';

const TARGET_RATIO = 1.3;
const SUNNYBROOK = process.env.SUNNYBROOK_DICOM ?? '../shared/data/sunnybrook/SCD0000101/dicom';
/** The phantom's MR tags, as `npm run pacs:demo` gives them (the MR only is timed here). */
const PHANTOM = PHANTOM_MR;
const AUTHOR = 'Ada Lovelace';

const { flags } = parseFlags(process.argv.slice(2));
const small = flags.has('small');
const count = (name: string, fallback: number) => {
  const n = flags.has(name) ? Number(flags.get(name)) : fallback;
  if (!Number.isInteger(n) || n < 1) throw new Error(`--${name} needs a whole number ≥ 1`);
  return n;
};
const phantomRounds = count('phantom-rounds', 5);
const sbRounds = count('rounds', 5);
const log = (s: string) => process.stderr.write(`${s}\n`);
const missing = orthancMissing();
if (missing) throw new Error(`bench:pacs needs Orthanc: ${missing}`);
const t00 = performance.now();
const s = (t0: number) => (performance.now() - t0) / 1000;

const phantomDir = small
  ? await ensurePhantomStudy('small', SMALL_PHANTOM, false, log)
  : await ensureDemoStudy(log);
const phantom = await openStudy(dirSource(phantomDir));
const work = mkdtempSync(join(tmpdir(), 'atrium-bench-pacs-'));
const pacs = await startOrthanc();
const server: DicomWebServer = { url: pacs.dicomWeb };

interface Case {
  name: string;
  folder: string;
  patientName: string;
  rounds: number;
}
interface LocalRun {
  seconds: number;
  steps: Record<string, number>;
}
interface PacsRun extends LocalRun {
  retrieveSeconds: number;
  firstImageSeconds: number;
  bytes: number;
  instances: number;
}

try {
  const mrGrid = phantom.manifest.grids[phantom.manifest.modalities.mr!.grid]!;
  const phases = phantom.manifest.modalities.mr!.phaseTimes.length;
  const phantomName = `${small ? 'small' : 'demo'} phantom (${mrGrid.dims.join('×')}, ${phases} phases)`;
  log(`writing the ${phantomName}'s MR as a DICOM cine…`);
  const cineFolder = join(work, 'phantom-cine');
  const cine = await writeStudyCine(phantom, cineFolder, PHANTOM);
  let t0 = performance.now();
  await pacs.seed(cine);
  log(`seeded Orthanc with the phantom: ${cine.length} instances in ${s(t0).toFixed(1)} s`);
  const cases: Case[] = [
    {
      name: phantomName,
      folder: cineFolder,
      patientName: PHANTOM.patientName,
      rounds: phantomRounds,
    },
  ];
  let sunnybrookNote = '';
  if (existsSync(SUNNYBROOK)) {
    t0 = performance.now();
    const n = await pacs.seed(dicomFiles(SUNNYBROOK));
    log(`seeded Orthanc with Sunnybrook: ${n} instances in ${s(t0).toFixed(1)} s`);
    cases.push({
      name: 'Sunnybrook SCD0000101 (SA cine)',
      folder: SUNNYBROOK,
      patientName: 'SCD0000101',
      rounds: sbRounds,
    });
  } else
    sunnybrookNote = `Sunnybrook: not measured (${SUNNYBROOK} is not there; SUNNYBROOK_DICOM to point elsewhere).`;

  // ---- retrieve: local and PACS, interleaved ----
  /** The source block the phantom's DICOMweb import gave its package. */
  const phantomFromPacs: { source?: unknown } = {};
  const retrieve = [];
  for (const c of cases) {
    const [hit] = await searchStudies(server, { patientName: c.patientName });
    if (!hit) throw new Error(`Orthanc does not list ${c.patientName}`);
    const localBytes = dicomFiles(c.folder).reduce((a, f) => a + statSync(f).size, 0);
    const locals: LocalRun[] = [];
    const remotes: PacsRun[] = [];
    const out = join(work, 'out');
    let measured = 0;
    const measure = async (mode: 'local' | 'pacs') => {
      rmSync(out, { recursive: true, force: true });
      log(`${c.name}: round ${Math.floor(measured++ / 2) + 1} of ${c.rounds}, ${mode}…`);
      const t = performance.now();
      if (mode === 'local') {
        const r = await runImport({ mr: [c.folder], out, label: 'bench' });
        locals.push({ seconds: s(t), steps: r.seconds });
        return s(t);
      }
      let first = NaN,
        retrieved = NaN;
      const r = await importFromDicomWeb({
        server,
        study: hit.studyInstanceUid,
        out,
        label: 'bench',
        onProgress: (p) => {
          // The retrieve's first progress past 0 is its first whole instance; the first step
          // that is neither the search nor a retrieve is the importer's (every instance written).
          const retrieving = p.step.startsWith('retrieve');
          if (retrieving && p.fraction > 0 && Number.isNaN(first)) first = s(t);
          if (!retrieving && p.step !== 'search series' && Number.isNaN(retrieved))
            retrieved = s(t);
        },
      });
      const seconds = s(t);
      remotes.push({
        seconds,
        steps: r.seconds,
        retrieveSeconds: retrieved,
        firstImageSeconds: first,
        bytes: r.retrieved.reduce((a, x) => a + x.bytes, 0),
        instances: r.retrieved.reduce((a, x) => a + (x.series.instances ?? 0), 0),
      });
      // The export's study gets the source block its DICOMweb import gave.
      if (c.folder === cineFolder)
        phantomFromPacs.source = (
          JSON.parse(readFileSync(join(out, 'manifest.json'), 'utf8')) as { source?: unknown }
        ).source;
      return seconds;
    };
    // local, PACS; then PACS, local; … (the order reversed every other round).
    const [local, remote] = await interleaved(['local', 'pacs'] as const, c.rounds, measure);
    rmSync(out, { recursive: true, force: true });
    const retrieveS = spread(remotes.map((x) => x.retrieveSeconds));
    const readMr = (runs: LocalRun[]) => spread(runs.map((x) => x.steps['read MR'] ?? NaN));
    const row = {
      series: c.name,
      rounds: c.rounds,
      instances: remotes[0]!.instances,
      bytes: remotes[0]!.bytes,
      localBytes,
      seconds: remote!,
      retrieveSeconds: retrieveS,
      firstImageSeconds: spread(remotes.map((x) => x.firstImageSeconds)),
      importAfterRetrieveSeconds: spread(remotes.map((x) => x.seconds - x.retrieveSeconds)),
      pacsReadMrSeconds: readMr(remotes),
      local: { seconds: local!, readMrSeconds: readMr(locals), steps: locals.at(-1)!.steps },
      pacsSteps: remotes.at(-1)!.steps,
      retrieveMBps: remotes[0]!.bytes / 1e6 / retrieveS.median,
      retrieveOverLocal: remote!.median / local!.median,
    };
    log(
      `${c.name}: local ${showSpread(local!)} s, PACS ${showSpread(remote!)} s (retrieve ${showSpread(retrieveS, 2)} s), ratio ${row.retrieveOverLocal.toFixed(3)}`,
    );
    retrieve.push(row);
  }

  // ---- export: the demo phantom's plan as SR, SEG and PDF, to a folder ----
  log('export: the plan in Node, the report printed by Chromium, the three objects…');
  // The phantom package with the source block its DICOMweb import gave (as the export test does).
  const withSource = join(work, 'with-source');
  cpSync(phantomDir, withSource, { recursive: true });
  if (!phantomFromPacs.source)
    throw new Error('the phantom imported from Orthanc has no source block');
  const manifest = JSON.parse(readFileSync(join(withSource, 'manifest.json'), 'utf8')) as object;
  writeFileSync(
    join(withSource, 'manifest.json'),
    JSON.stringify({ ...manifest, source: phantomFromPacs.source }, null, 1),
  );
  const study = await openStudy(dirSource(withSource));
  t0 = performance.now();
  const { ctx, warnings: contextWarnings } = await exportContext(study, server);
  const contextSeconds = s(t0);
  t0 = performance.now();
  const input = await planReportInput(study, AUTHOR);
  const planSeconds = s(t0);
  const html = reportHtml(input);
  const browser = await launchChromium();
  const chromiumVersion = browser.version();
  let pdf: Uint8Array;
  let printSeconds: number;
  try {
    const doc = await browser.newPage();
    t0 = performance.now();
    await doc.setContent(html, { waitUntil: 'load' });
    // scripts/headlessReport.ts's print settings.
    pdf = new Uint8Array(
      await doc.pdf({
        format: 'A4',
        printBackground: true,
        margin: { top: '12mm', bottom: '12mm', left: '10mm', right: '10mm' },
      }),
    );
    printSeconds = s(t0);
  } finally {
    await browser.close();
  }
  const EXPORT_ROUNDS = 3;
  const exportRuns: number[] = [];
  let files: { name: string; bytes: number }[] = [];
  let exportWarnings: string[] = [];
  for (let r = 0; r < EXPORT_ROUNDS; r++) {
    const out = join(work, `export-${r}`);
    t0 = performance.now();
    const x = await exportPlan({ study, report: input, pdf, ctx, out });
    exportRuns.push(s(t0));
    files = x.files.map((f) => ({ name: f.name, bytes: f.bytes.length }));
    exportWarnings = x.warnings;
    rmSync(out, { recursive: true, force: true });
  }
  const sizeOf = (n: string) => files.find((f) => f.name === n)!.bytes;
  const exportSpread = spread(exportRuns);
  const exported = {
    study: phantomName,
    srBytes: sizeOf('sr.dcm'),
    segBytes: sizeOf('seg.dcm'),
    pdfBytes: sizeOf('report.dcm'),
    reportPdfBytes: pdf.length,
    seconds: exportSpread.median,
    secondsSpread: exportSpread,
    rounds: EXPORT_ROUNDS,
    contextSeconds,
    planSeconds,
    printSeconds,
    warnings: [...contextWarnings, ...exportWarnings],
  };

  // ---- report ----
  const targets = retrieve.map((r) => ({
    what: `${r.series}: PACS / local ${r.retrieveOverLocal.toFixed(2)} (target ≤ ${TARGET_RATIO})`,
    met: r.retrieveOverLocal <= TARGET_RATIO,
  }));
  const totalSeconds = s(t00);
  const env = environment(chromiumVersion, 'n/a (CPU; Chromium prints the PDF only)');
  const result = {
    environment: { ...env, orthanc: 'Debian orthanc + orthanc-dicomweb, loopback' },
    run: {
      phantom: small ? 'small' : 'demo',
      phantomRounds,
      sunnybrookRounds: sbRounds,
      totalSeconds,
    },
    targets: { retrieveOverLocal: TARGET_RATIO },
    retrieve,
    retrieveOverLocal: Math.max(...retrieve.map((r) => r.retrieveOverLocal)),
    export: exported,
  };
  writeBenchJson('pacs', result, 1);

  const MB = (b: number) => (b / 1e6).toFixed(1);
  const retrieveTable = table(
    [
      'series',
      'rounds',
      'instances',
      'MB',
      'local import (s)',
      'PACS: retrieve + import (s)',
      'retrieve (s)',
      'first image (s)',
      'PACS / local',
    ],
    retrieve.map((r) => [
      r.series,
      r.rounds,
      r.instances,
      MB(r.bytes),
      showSpread(r.local.seconds),
      showSpread(r.seconds),
      showSpread(r.retrieveSeconds, 2),
      showSpread(r.firstImageSeconds, 3),
      r.retrieveOverLocal.toFixed(3),
    ]),
  );
  const whereTable = table(
    [
      'series',
      'PACS: WADO-RS retrieve (s)',
      'PACS: import after it (s)',
      'of which reading the files (s)',
      'local: import (s)',
      'of which reading the files (s)',
      'retrieve MB/s',
    ],
    retrieve.map((r) => [
      r.series,
      r.retrieveSeconds.median.toFixed(2),
      r.importAfterRetrieveSeconds.median.toFixed(1),
      r.pacsReadMrSeconds.median.toFixed(1),
      r.local.seconds.median.toFixed(1),
      r.local.readMrSeconds.median.toFixed(1),
      r.retrieveMBps.toFixed(0),
    ]),
  );
  const exportTable = table(
    ['object', 'bytes'],
    [
      ['sr.dcm (Comprehensive SR, TID 1500)', exported.srBytes],
      ['seg.dcm (binary SEG, every phase)', exported.segBytes],
      ['report.dcm (Encapsulated PDF)', exported.pdfBytes],
    ],
  );
  const ranLine = `Run: the ${phantomName} in ${phantomRounds} round(s)${retrieve.length > 1 ? `, Sunnybrook in ${sbRounds}` : ''}; each round imports the series from its files and from Orthanc (order alternating by round), medians (range) over the rounds; the whole bench took ${(totalSeconds / 60).toFixed(1)} min.`;
  const share = retrieve.map(
    (r) =>
      `${r.series}: of the PACS import's ${r.seconds.median.toFixed(1)} s, ${r.retrieveSeconds.median.toFixed(2)} s are the retrieve (${((100 * r.retrieveSeconds.median) / r.seconds.median).toFixed(0)} %) and ${r.pacsReadMrSeconds.median.toFixed(1)} s the importer reading the files (${r.local.readMrSeconds.median.toFixed(1)} s from disk)`,
  );
  const exportLine = `Export of the ${phantomName}'s plan to a folder (\`exportPlan\`, Node: build, encode and write the three objects; median of ${EXPORT_ROUNDS}): ${showSpread(exportSpread, 3)} s. Apart from it: the patient and study read back from Orthanc ${contextSeconds.toFixed(2)} s, the plan measured in Node ${planSeconds.toFixed(1)} s, the report's PDF printed by Chromium ${printSeconds.toFixed(2)} s (${pdf.length} bytes; from \`reportHtml\` of the Node plan, so without the device views the app's report carries).`;
  const md = [
    '# PACS benchmark: the study in over DICOMweb, the plan out as DICOM',
    '',
    `Measured by \`npm run bench:pacs\` on ${env.machine}, Node ${env.node}, ${result.environment.orthanc}, ${env.browser} for the PDF; ${env.date}.`,
    '',
    ranLine,
    '',
    '## Retrieve: from Orthanc beside the same files from disk',
    '',
    'PACS: `importFromDicomWeb` (QIDO-RS series search, WADO-RS retrieve written instance by instance to its resumable store, each header parsed as it lands, then the importer on those files from memory); retrieve = from the call to the importer’s first step; first image = from the call to the first whole instance. Local: `runImport` on the folder (each header read once, as on the PACS side).',
    '',
    retrieveTable,
    '',
    targetsLine(targets),
    ...(sunnybrookNote ? ['', sunnybrookNote] : []),
    '',
    '## Where the time goes',
    '',
    whereTable,
    '',
    ...share.map((x) => `- ${x}.`),
    '',
    '## Export: the plan as SR, SEG and PDF',
    '',
    exportTable,
    '',
    exportLine,
    ...(exported.warnings.length
      ? ['', `Warnings: ${exported.warnings.join('; ')}.`]
      : ['', 'No export warnings (the SEG names its source MR frames).']),
    '',
  ].join('\n');
  publishReport('pacs', md, [
    '',
    `Measured by \`npm run bench:pacs\` on ${env.machine}, Orthanc on loopback. ${ranLine}`,
    '',
    retrieveTable,
    '',
    `${targetsLine(targets)} ${share.join('; ')}.`,
    '',
    `Export (${phantomName}): SR ${exported.srBytes} bytes, SEG ${exported.segBytes} bytes, PDF ${exported.pdfBytes} bytes, ${exported.seconds.toFixed(3)} s to build, encode and write them in Node (the PDF's printing in Chromium, ${printSeconds.toFixed(2)} s, apart). Details: [docs/bench/pacs.md](docs/bench/pacs.md).`,
    '',
  ]);
} finally {
  await pacs.stop();
  rmSync(work, { recursive: true, force: true });
}
