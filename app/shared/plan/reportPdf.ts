/**
 * The plan report as a PDF made without a browser's print (issue 32: the app's "Send Plan to
 * PACS…" makes it in the page; Node tests call it as it is): the same words, numbers and
 * figures as the HTML report (reportText.ts) on A4 pages — title, study, summary,
 * participants, device and pose, fit warnings, the defect through the cycle with its per-phase
 * table, the rim diagrams, the app's device views, the comments with their verification, the
 * footnote. Text is real text in an embedded TrueType font (DejaVu Sans in the app: Latin,
 * Greek, Cyrillic, Armenian, Georgian and more), subset to the glyphs used, so names survive in
 * the scripts the font covers and the PDF is searchable; the characters it lacks (CJK, for one)
 * come back as a warning. No bidirectional reordering or shaping: Hebrew and Arabic names are
 * drawn in their stored order. The figures arrive as images (the page rasterises
 * `reportFigures`' SVG); the views are the input's JPEG or PNG data URLs. Pure (pdf-lib).
 */
import fontkit from '@pdf-lib/fontkit';
import { PDFDocument, type PDFImage } from 'pdf-lib';
import { createFlow, INK, type Cell, type Flow } from './pdfFlow.ts';
import * as words from './reportText.ts';
import type { ReportInput } from './reportText.ts';

export interface ReportPdfAssets {
  /** TrueType or OpenType fonts: regular and bold (DejaVuSans.ttf, DejaVuSans-Bold.ttf). */
  fonts: { regular: Uint8Array; bold: Uint8Array };
  /** `reportFigures(r)` as PNG or JPEG bytes: the cycle plot, and each rim diagram by phase. */
  figures: { cycle: Uint8Array | null; rims: { phase: number; image: Uint8Array }[] };
}

const isPng = (b: Uint8Array) => b[0] === 0x89 && b[1] === 0x50 && b[2] === 0x4e && b[3] === 0x47;
const isJpeg = (b: Uint8Array) => b[0] === 0xff && b[1] === 0xd8;

/** PNG or JPEG bytes embedded; anything else refused by name. */
async function embedImage(doc: PDFDocument, bytes: Uint8Array, what: string): Promise<PDFImage> {
  if (isPng(bytes)) return doc.embedPng(bytes);
  if (isJpeg(bytes)) return doc.embedJpg(bytes);
  throw new Error(`${what} is neither a PNG nor a JPEG`);
}

/** A view's data URL as bytes, or null when it is not a base64 PNG or JPEG one. */
function dataUrlBytes(url: string): Uint8Array | null {
  const m = /^data:image\/(?:png|jpeg);base64,([A-Za-z0-9+/=\s]+)$/.exec(url);
  if (!m) return null;
  try {
    return Uint8Array.from(atob(m[1]!.replace(/\s/g, '')), (c) => c.charCodeAt(0));
  } catch {
    return null;
  }
}

function header(f: Flow, r: ReportInput) {
  const s = words.summaryText(r);
  f.heading(words.REPORT_TITLE, 1);
  f.paragraph(words.studyLine(r), { after: 1 });
  f.paragraph(words.provenanceLine(r), { size: 7.5, color: INK.muted });
  f.paragraph([{ text: s.largest, bold: true }, { text: s.rest }]);
  f.paragraph(s.device);
  f.heading('Participants', 2);
  f.table(
    [
      { title: 'Name', width: 3 },
      { title: 'Role', width: 3 },
      { title: 'Identity key', width: 2 },
    ],
    r.participants.map((p) => [p.name, p.role, p.fingerprint ?? { text: '–', color: INK.muted }]),
  );
  f.heading('Device and pose', 2);
  for (const line of words.devicePose(r)) f.paragraph(line);
  f.heading('Fit warnings', 2);
  if (!r.fit.warnings.length) f.paragraph(words.noWarningsText(r));
  for (const w of r.fit.warnings)
    f.paragraph(
      [
        { text: '• ' },
        {
          text: w.text,
          bold: w.severity === 'danger',
          color:
            w.severity === 'danger'
              ? INK.danger
              : w.severity === 'caution'
                ? INK.caution
                : INK.text,
        },
      ],
      { indent: 6 },
    );
}

function cycle(f: Flow, r: ReportInput, figure: PDFImage | null) {
  f.heading('The defect through the cycle', 2);
  if (figure) f.images([{ image: figure }], { columns: 1, maxWidth: 340 * 0.75 * 1.2 });
  const columns = words.PHASE_COLUMNS.map((title, i) => ({
    title,
    width: i === 0 ? 1.1 : 1,
    align: 'right' as const,
  }));
  const rows = words.phaseRows(r).map((p): Cell[] => {
    const lead = [p.phase, p.rr];
    if ('reason' in p) return [...lead, { text: p.reason, span: words.PHASE_COLUMNS.length - 2 }];
    return [
      ...lead,
      ...p.cells.map((text, i) =>
        p.deficient[i - 3] ? { text, bold: true, color: INK.danger } : text,
      ),
    ];
  });
  f.table(columns, rows, { size: 7.5 });
  f.paragraph(words.RIMS_NOTE, { size: 8, color: INK.muted, after: 1 });
  for (const line of words.rimSources(r))
    f.paragraph(`• ${line}`, { size: 8, color: INK.muted, indent: 6, after: 1 });
}

/** The threads: each comment's author, verification and time, its text; its replies indented. */
function comments(f: Flow, r: ReportInput) {
  f.heading('Comments', 2);
  if (!r.comments.length) f.paragraph('No comments.', { color: INK.muted });
  const entry = (
    c: Parameters<typeof words.commentMeta>[0] & { author: string; text: string },
    indent: number,
  ) => {
    const by = [
      { text: c.author, bold: true },
      { text: `  ${words.commentMeta(c)}`, color: INK.muted },
    ];
    f.paragraph(by, { indent, after: 1 });
    f.paragraph(c.text, { indent: indent + 12 });
  };
  for (const c of r.comments) {
    entry(c, 0);
    for (const x of c.replies) entry(x, 24);
  }
}

/** The report's PDF, and what it could not show (glyphs, views). */
export async function reportPdf(
  r: ReportInput,
  assets: ReportPdfAssets,
): Promise<{ bytes: Uint8Array; warnings: string[] }> {
  const warnings: string[] = [];
  const doc = await PDFDocument.create();
  doc.registerFontkit(fontkit);
  // A subset's name carries a six-letter tag (PDF 32000-1 §9.6.4), which pdf-lib leaves out.
  const embed = (bytes: Uint8Array, tag: string) =>
    doc.embedFont(bytes, {
      subset: true,
      customName: `${tag}+${fontkit.create(bytes).postscriptName ?? 'Font'}`,
    });
  const [regular, bold] = await Promise.all([
    embed(assets.fonts.regular, 'ATRREG'),
    embed(assets.fonts.bold, 'ATRBLD'),
  ]);
  doc.setTitle(`${words.REPORT_TITLE} — ${r.study.label}`);
  doc.setAuthor(r.participants[0]?.name ?? r.app);
  doc.setSubject(`Study package sha256 ${r.study.checksum}`);
  doc.setCreator(r.app);
  doc.setProducer(`${r.app} (pdf-lib)`);
  doc.setLanguage('en');
  const made = new Date(r.generatedAt);
  if (Number.isFinite(made.getTime())) doc.setCreationDate(made);

  const f = createFlow(doc, { regular, bold });
  header(f, r);
  const cycleImage = assets.figures.cycle
    ? await embedImage(doc, assets.figures.cycle, 'the cycle plot')
    : null;
  cycle(f, r, cycleImage);
  f.heading('Rim diagram (en face, from the right atrium)', 2);
  const rims = [];
  for (const x of assets.figures.rims)
    rims.push({
      image: await embedImage(doc, x.image, `the rim diagram of phase ${x.phase + 1}`),
      caption: `Phase ${x.phase + 1}${x.phase === r.endDiastole ? ' (ED)' : x.phase === r.plan.largest?.phase ? ' (largest defect)' : ''}`,
    });
  if (rims.length) f.images(rims, { columns: 2, maxWidth: 260 * 0.75 * 1.2 });
  else f.paragraph('No diagram was drawn.', { color: INK.muted });
  f.heading('Device views', 2);
  const views = [];
  for (const v of r.views) {
    const bytes = dataUrlBytes(v.png);
    if (!bytes || !(isPng(bytes) || isJpeg(bytes))) {
      warnings.push(`the view “${v.label}” is not a PNG or JPEG image: it is left out of the PDF`);
      continue;
    }
    views.push({
      image: await embedImage(doc, bytes, `the view “${v.label}”`),
      caption: words.viewCaption(r, v),
    });
  }
  if (views.length) f.images(views, { columns: 3 });
  else f.paragraph('No views were rendered.', { color: INK.muted });
  comments(f, r);
  f.paragraph(words.footer(r), { size: 8, color: INK.muted });
  f.finish((page, pages) => `${words.REPORT_TITLE} — ${r.study.label} · page ${page} of ${pages}`);
  if (f.missing.size) {
    const chars = [...f.missing];
    const named = chars
      .slice(0, 8)
      .map((c) => `U+${c.codePointAt(0)!.toString(16).toUpperCase().padStart(4, '0')}`)
      .join(', ');
    warnings.push(
      `the report's font has no glyph for ${chars.length} character${chars.length > 1 ? 's' : ''} (${named}${chars.length > 8 ? ', …' : ''}): ${chars.length > 1 ? 'they show' : 'it shows'} as a box in the PDF (the HTML report shows them)`,
    );
  }
  return { bytes: await doc.save({ useObjectStreams: true }), warnings };
}
