/**
 * npm run report -- [--study <dir>] [--session <session.atrium.json>] [--author <name>]
 *   [--out <plan.html>] [--pdf <plan.pdf>]
 *
 * The plan report without a window (headlessReport.ts: the app itself in headless Chromium, the
 * study opened, the session merged from a snapshot), the HTML written, and its PDF printed by
 * Chromium. Without --study, the demo phantom; without --session, the study's own plan with
 * the device placed in the defect at the suggested size. `npm run export` sends the same plan
 * to a PACS as DICOM.
 */
import { mkdirSync, writeFileSync } from 'node:fs';
import { dirname, resolve } from 'node:path';
import { ensureDemoStudy } from './demoStudy.ts';
import { parseFlags } from '../preprocess/cli/args.ts';
import { headlessReport, readSessionSnapshot } from './headlessReport.ts';

const { flags } = parseFlags(process.argv.slice(2));
const log = (s: string) => process.stderr.write(`${s}\n`);
const out = resolve(flags.get('out') ?? 'plan-report.html');
const pdfPath = resolve(flags.get('pdf') ?? out.replace(/\.html?$/i, '') + '.pdf');
const session = flags.has('session') ? readSessionSnapshot(resolve(flags.get('session')!)) : null;
const study = flags.has('study') ? resolve(flags.get('study')!) : await ensureDemoStudy(log);

const r = await headlessReport({ study, session, author: flags.get('author'), log });
mkdirSync(dirname(out), { recursive: true });
mkdirSync(dirname(pdfPath), { recursive: true });
writeFileSync(out, r.html);
writeFileSync(pdfPath, r.pdf);
log(`wrote ${out} (${(r.html.length / 1024).toFixed(0)} KB) and ${pdfPath}: ${r.summary}`);
