/**
 * The plan report's PDF as the app makes it in the page (app/shared/plan/reportPdf.ts, called
 * here as the page calls it, with the DejaVu Sans the web build bundles): read back by pdf-lib
 * and by poppler — an independent reader — as a user's viewer or a PACS's indexer would:
 * `pdftotext` finds the report's words as text (the study, names in Cyrillic and Greek, each
 * phase's row of diameters, area and rims in order, the fit warnings, the comments with their
 * verification), on A4 pages that break where the content runs long, every word inside the
 * margins (`pdftotext -bbox`), each page's footer; `pdffonts` the two fonts embedded as
 * subsets with a Unicode map; `pdfimages` every figure and view. What it cannot show (a CJK
 * name, a view that is not an image) comes back as a warning, and the rest is all there.
 * The plan: the small phantom's, measured in Node (tests/support/planInput.ts).
 */
import { execFile } from 'node:child_process';
import { existsSync, readFileSync, writeFileSync } from 'node:fs';
import { createRequire } from 'node:module';
import { delimiter, join } from 'node:path';
import { promisify } from 'node:util';
import { PDFDocument, PageSizes } from 'pdf-lib';
import { afterAll, beforeAll, beforeEach, describe, expect, it } from 'vitest';
import { openStudy } from '../../app/shared/study/reader.ts';
import { reportPdf } from '../../app/shared/plan/reportPdf.ts';
import { reportHtml } from '../../app/shared/plan/report.ts';
import { phaseRows, summaryText, type ReportInput } from '../../app/shared/plan/reportText.ts';
import { SMALL_PHANTOM } from '../../preprocess/import/exportPhantom.ts';
import { dirSource } from '../../preprocess/studyFs.ts';
import { ensurePhantomStudy } from '../../scripts/demoStudy.ts';
import { tempDir } from '../support/importFixtures.ts';
import { planReportInput } from '../support/planInput.ts';
import { encodePng } from '../support/png.ts';

const exec = promisify(execFile);
const POPPLER = ['pdftotext', 'pdffonts', 'pdfimages'];
const missing = POPPLER.some(
  (b) => !(process.env.PATH ?? '').split(delimiter).some((d) => d && existsSync(join(d, b))),
)
  ? 'poppler-utils is not installed (apt-get install poppler-utils): pdftotext, pdffonts and pdfimages read the PDF'
  : null;
const { dir, remove } = tempDir();
const font = (name: string) =>
  new Uint8Array(
    readFileSync(createRequire(import.meta.url).resolve(`dejavu-fonts-ttf/ttf/${name}`)),
  );
const FONTS = { regular: font('DejaVuSans.ttf'), bold: font('DejaVuSans-Bold.ttf') };
const NAMES = { cyrillic: 'Мария Иванова', greek: 'Γιώργος Παπαδόπουλος', cjk: '王小明' };
const LONG = `Rims checked on every phase.\nSecond line: ${'the posterior rim is thin '.repeat(40)}and ${'x'.repeat(300)}`;

/** A PNG of w × h, one colour: stands in for a rasterised figure or a rendered view. */
const png = (w: number, h: number, rgb: [number, number, number]) => {
  const px = new Uint8Array(w * h * 4);
  for (let i = 0; i < px.length; i += 4) px.set([...rgb, 255], i);
  return new Uint8Array(encodePng(w, h, px));
};
const dataUrl = (b: Uint8Array) => `data:image/png;base64,${Buffer.from(b).toString('base64')}`;

let input: ReportInput;
let out: { bytes: Uint8Array; warnings: string[] };
const file = join(dir, 'report.pdf');
const poppler = async (cmd: string, args: string[]) =>
  (await exec(cmd, [...args, file, ...(cmd === 'pdftotext' ? ['-'] : [])], { maxBuffer: 1 << 26 }))
    .stdout;

beforeAll(async () => {
  if (missing) return;
  const study = await openStudy(dirSource(await ensurePhantomStudy('small', SMALL_PHANTOM, false)));
  input = await planReportInput(study, 'Ada Lovelace');
  input.participants.push(
    { name: NAMES.cyrillic, role: 'present', fingerprint: null },
    { name: NAMES.greek, role: 'commented', fingerprint: 'abcd 1234 ef56 7890' },
    { name: NAMES.cjk, role: 'present', fingerprint: null },
  );
  const views = ['Left atrium en face', 'Right atrium en face', 'Side'];
  input.views = [0, 2].flatMap((phase) =>
    views.map((label) => ({ label, phase, png: dataUrl(png(320, 240, [40, 40, 40])) })),
  );
  input.views.push({ label: 'Broken', phase: 0, png: 'data:text/plain;base64,aGVsbG8=' });
  input.comments = Array.from({ length: 6 }, (_, i) => ({
    author: i % 2 ? NAMES.greek : NAMES.cyrillic,
    verified: i % 2 ? 'unverified (not signed)' : 'verified · key abcd 1234 ef56 7890',
    time: `2026-01-0${i + 1}T10:00:00.000Z`,
    phase: i % 4,
    text: i === 0 ? LONG : `Comment ${i + 1}: aortic rim adequate.`,
    status: i === 1 ? 'resolved' : 'open',
    replies:
      i === 0
        ? [
            {
              author: 'Ada Lovelace',
              verified: 'verified · key 1f2e 3d4c 5b6a 7980',
              time: '2026-01-02T09:00:00.000Z',
              text: 'Agreed.',
              status: 'open',
            },
          ]
        : [],
  }));
  out = await reportPdf(input, {
    fonts: FONTS,
    figures: {
      cycle: png(680, 340, [255, 255, 255]),
      rims: [0, input.plan.largest!.phase].map((phase) => ({
        phase,
        image: png(520, 520, [250, 250, 250]),
      })),
    },
  });
  writeFileSync(file, out.bytes);
}, 120_000);
afterAll(() => remove());
beforeEach((ctx) => ctx.skip(!!missing, missing ?? ''));

const flat = (s: string) => s.replace(/\s+/g, ' ');

describe('the same report as HTML (report.ts)', () => {
  it("a peer's words are escaped and bidi-isolated: a U+202E or a tag in them reorders or runs nothing", () => {
    const evil = '\u202Eexe.txt <script>alert(1)</script>';
    const html = reportHtml({
      ...input,
      participants: [...input.participants, { name: evil, role: 'present', fingerprint: null }],
      comments: [
        ...input.comments,
        { ...input.comments[1]!, author: evil, text: evil, replies: [] },
      ],
    });
    expect(html).not.toContain('<script>alert');
    const escaped = '\u202Eexe.txt &lt;script&gt;alert(1)&lt;/script&gt;';
    // Every occurrence sits inside its own <bdi>: the name in the table, the author, the text.
    const all = html.split(escaped).length - 1;
    expect(all).toBe(3);
    expect(html.split(`<bdi>${escaped}</bdi>`).length - 1).toBe(all);
    for (const n of Object.values(NAMES)) expect(html).toContain(`<bdi>${n}</bdi>`);
  });
});

describe('the plan report as a PDF made without a browser', () => {
  it('parses, on A4 pages that break where the content runs long, each with its footer', async () => {
    const doc = await PDFDocument.load(out.bytes);
    const pages = doc.getPageCount();
    expect(pages).toBeGreaterThanOrEqual(3); // the views and the long comment run over
    for (const p of doc.getPages()) {
      const { width, height } = p.getSize();
      expect([width, height]).toEqual(PageSizes.A4);
    }
    expect(doc.getTitle()).toBe(`ASD closure plan — ${input.study.label}`);
    expect(doc.getAuthor()).toBe('Ada Lovelace');
    const text = flat(await poppler('pdftotext', ['-raw']));
    for (let i = 1; i <= pages; i++)
      expect(text).toContain(`ASD closure plan — ${input.study.label} · page ${i} of ${pages}`);
  });

  it("its text is the report's: the study, names in Cyrillic and Greek, every phase's row, the warnings, the comments", async () => {
    const text = flat(await poppler('pdftotext', ['-raw']));
    expect(text).toContain(input.study.label);
    expect(text).toContain(input.study.checksum.slice(0, 40));
    const s = summaryText(input);
    expect(text).toContain(flat(s.largest + s.rest));
    expect(text).toMatch(/Largest defect \d+\.\d × \d+\.\d mm at phase \d/);
    for (const name of [NAMES.cyrillic, NAMES.greek]) expect(text).toContain(name);
    // Each phase's row in order: phase, R-R, max, min, area, the five rims, the septum.
    const rows = phaseRows(input);
    expect(rows).toHaveLength(input.study.mrPhases);
    for (const r of rows) {
      if ('reason' in r) throw new Error(`phase ${r.phase} was not measured: ${r.reason}`);
      expect(text).toContain(`${r.phase} ${r.rr} ${r.cells.join(' ')}`);
    }
    expect(input.fit.warnings.length).toBeGreaterThan(0);
    for (const w of input.fit.warnings) expect(text).toContain(w.text);
    expect(text).toContain(
      `${NAMES.cyrillic} verified · key abcd 1234 ef56 7890 · 2026-01-01T10:00:00.000Z · phase 1`,
    );
    expect(text).toContain(
      `${NAMES.greek} unverified (not signed) · 2026-01-02T10:00:00.000Z · phase 2 · resolved`,
    );
    expect(text).toContain('Comment 6: aortic rim adequate.');
    expect(text).toContain('Agreed.');
    expect(text).toContain('Rims checked on every phase.');
    expect(text).toContain('Fit warnings');
  });

  it('every word lies inside the page margins, the over-long word broken between characters', async () => {
    const html = await poppler('pdftotext', ['-bbox']);
    const words = [
      ...html.matchAll(
        /<word xMin="([\d.]+)" yMin="([\d.]+)" xMax="([\d.]+)" yMax="([\d.]+)">([^<]*)</g,
      ),
    ];
    expect(words.length).toBeGreaterThan(500);
    const [W, H] = PageSizes.A4;
    for (const [, x0, y0, x1, y1, w] of words) {
      expect(Number(x0), w).toBeGreaterThanOrEqual(41);
      expect(Number(x1), w).toBeLessThanOrEqual(W - 41);
      expect(Number(y0), w).toBeGreaterThanOrEqual(41);
      expect(Number(y1), w).toBeLessThanOrEqual(H - 20);
    }
    const xs = words.map((m) => m[5]!).filter((w) => /^x+$/.test(w));
    expect(xs.join('')).toBe('x'.repeat(300));
    expect(xs.length).toBeGreaterThan(1);
  });

  it('embeds its two fonts as subsets with a Unicode map, and every figure and view as an image', async () => {
    const fonts = (await poppler('pdffonts', [])).split('\n').slice(2).filter(Boolean);
    expect(fonts).toHaveLength(2);
    for (const f of fonts) {
      expect(f).toMatch(/^[A-Z]{6}\+DejaVuSans(-Bold)?\s/); // a subset's tag
      expect(f).toMatch(/\byes\s+yes\s+yes\b/); // embedded, subset, ToUnicode
    }
    const images = (await poppler('pdfimages', ['-list'])).split('\n').slice(2).filter(Boolean);
    // The cycle plot, two rim diagrams, six views; the broken one left out.
    expect(images).toHaveLength(1 + 2 + 6);
    expect(images.filter((l) => /\s320\s+240\s/.test(l))).toHaveLength(6);
  });

  it('says what it could not show: the CJK name, the view that is not an image', () => {
    expect(out.warnings).toEqual([
      'the view “Broken” is not a PNG or JPEG image: it is left out of the PDF',
      "the report's font has no glyph for 3 characters (U+738B, U+5C0F, U+660E): they show as a box in the PDF (the HTML report shows them)",
    ]);
  });

  it('a report without views or comments, and figures that are not images, are refused by name', async () => {
    const bare = {
      ...input,
      views: [],
      comments: [],
      participants: input.participants.slice(0, 1),
    };
    const r = await reportPdf(bare, { fonts: FONTS, figures: { cycle: null, rims: [] } });
    expect(r.warnings).toEqual([]);
    writeFileSync(file, r.bytes);
    const text = flat(await poppler('pdftotext', ['-raw']));
    expect(text).toContain('No views were rendered.');
    expect(text).toContain('No comments.');
    expect((await PDFDocument.load(r.bytes)).getPageCount()).toBe(1);
    await expect(
      reportPdf(bare, { fonts: FONTS, figures: { cycle: new Uint8Array([1, 2, 3]), rims: [] } }),
    ).rejects.toThrow('the cycle plot is neither a PNG nor a JPEG');
  });
});
