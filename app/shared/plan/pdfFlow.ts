/**
 * A small flowing layout on pdf-lib, for the plan report's PDF (reportPdf.ts): A4 pages with
 * margins; headings kept with what follows them; paragraphs of styled runs wrapped at spaces (a
 * word wider than the line, or a script written without spaces, breaks between characters);
 * tables whose rows break across pages with the head drawn again; rows of images with captions;
 * a footer line on every page. Text is drawn as text in the embedded font, so the PDF is
 * searchable; the characters the font has no glyph for are collected (`missing`) for the
 * caller to name. Pure (pdf-lib only).
 */
import {
  PageSizes,
  rgb,
  type PDFDocument,
  type PDFFont,
  type PDFImage,
  type PDFPage,
  type RGB,
} from 'pdf-lib';

const hex = (h: string) =>
  rgb(
    parseInt(h.slice(1, 3), 16) / 255,
    parseInt(h.slice(3, 5), 16) / 255,
    parseInt(h.slice(5, 7), 16) / 255,
  );

/** The report page's colours (report.ts's STYLE). */
export const INK = {
  text: hex('#212529'),
  muted: hex('#6c757d'),
  danger: hex('#c92a2a'),
  caution: hex('#a15c00'),
  rule: hex('#dee2e6'),
  head: hex('#f1f3f5'),
} as const;

/** A stretch of text in one style. */
export interface Run {
  text: string;
  bold?: boolean;
  color?: RGB;
}
/** A table cell: its text, and how many columns it spans (1 by default). */
export type Cell = string | (Run & { span?: number });

export interface Column {
  title: string;
  /** A share of the content width (the shares are normalised). */
  width: number;
  align?: 'left' | 'right';
}

export interface Flow {
  /** The content width, pt. */
  readonly width: number;
  heading(text: string, level: 1 | 2): void;
  paragraph(
    runs: string | Run[],
    o?: { size?: number; color?: RGB; indent?: number; after?: number },
  ): void;
  table(columns: Column[], rows: Cell[][], o?: { size?: number }): void;
  images(
    items: { image: PDFImage; caption?: string }[],
    o: { columns: number; maxWidth?: number; maxHeight?: number },
  ): void;
  /** The footer line of each page, once every page is laid out. */
  finish(footer: (page: number, pages: number) => string): void;
  /** Characters drawn that the fonts have no glyph for. */
  readonly missing: ReadonlySet<string>;
}

const [PAGE_W, PAGE_H] = PageSizes.A4;
const MARGIN = 42;
const BOTTOM = MARGIN + 14; // the footer line sits below this
const LEADING = 1.35;
const PAD = 3;

interface Piece {
  text: string;
  font: PDFFont;
  color: RGB;
  width: number;
}

// Control characters have no glyph and no place on a line: a tab is a space.
const clean = (s: string) =>
  [...s.replace(/\t/g, ' ')].filter((c) => c === '\n' || (c >= ' ' && c !== '\x7f')).join('');

/**
 * The runs as lines of pieces no wider than `max` at `size`: broken at spaces (a space at a
 * break goes), at newlines, and between the characters of a word wider than the line. `note`
 * hears every run's text in its font (for the glyphs it lacks).
 */
function wrapRuns(
  runs: Run[],
  o: {
    size: number;
    max: number;
    color: RGB;
    fonts: { regular: PDFFont; bold: PDFFont };
    note(font: PDFFont, text: string): void;
  },
): Piece[][] {
  const { size, max } = o;
  const lines: Piece[][] = [[]];
  let x = 0;
  const put = (text: string, font: PDFFont, c: RGB) => {
    const w = font.widthOfTextAtSize(text, size);
    const line = lines[lines.length - 1]!;
    if (x + w > max && line.length) {
      if (!text.trim()) return;
      lines.push([]);
      x = 0;
      return put(text, font, c);
    }
    if (w > max) {
      let part = '';
      for (const ch of text) {
        if (part && font.widthOfTextAtSize(part + ch, size) > max) {
          put(part, font, c);
          part = '';
        }
        part += ch;
      }
      return put(part, font, c);
    }
    if (!line.length && !text.trim()) return; // no space at a line's start
    line.push({ text, font, color: c, width: w });
    x += w;
  };
  for (const r of runs) {
    const font = r.bold ? o.fonts.bold : o.fonts.regular;
    const text = clean(r.text);
    o.note(font, text);
    text.split('\n').forEach((para, i) => {
      if (i) {
        lines.push([]);
        x = 0;
      }
      for (const token of para.split(/(\s+)/)) if (token) put(token, font, r.color ?? o.color);
    });
  }
  return lines;
}

export function createFlow(doc: PDFDocument, fonts: { regular: PDFFont; bold: PDFFont }): Flow {
  const width = PAGE_W - 2 * MARGIN;
  const glyphs = new Map<PDFFont, Set<number>>();
  const missing = new Set<string>();
  let page: PDFPage = doc.addPage([PAGE_W, PAGE_H]);
  let y = PAGE_H - MARGIN;

  const newPage = () => {
    page = doc.addPage([PAGE_W, PAGE_H]);
    y = PAGE_H - MARGIN;
  };
  /** A page break unless `h` pt fit above the bottom margin (a fresh page takes anything). */
  const ensure = (h: number) => {
    if (y - h < BOTTOM && y < PAGE_H - MARGIN) newPage();
  };
  const note = (font: PDFFont, text: string) => {
    let set = glyphs.get(font);
    if (!set) glyphs.set(font, (set = new Set(font.getCharacterSet())));
    for (const c of text) if (!set.has(c.codePointAt(0)!) && c.trim()) missing.add(c);
  };
  const wrap = (runs: Run[], size: number, max: number, color: RGB) =>
    wrapRuns(runs, { size, max, color, fonts, note });

  const drawLine = (line: Piece[], x: number, baseline: number, size: number) => {
    for (const p of line) {
      page.drawText(p.text, { x, y: baseline, size, font: p.font, color: p.color });
      x += p.width;
    }
  };
  const lineWidth = (line: Piece[]) => line.reduce((n, p) => n + p.width, 0);

  const flow: Flow = {
    width,
    missing,
    heading(text, level) {
      const size = level === 1 ? 18 : 12.5;
      const lines = wrap([{ text, bold: true }], size, width, INK.text);
      const h = lines.length * size * LEADING;
      ensure(h + (level === 1 ? 0 : 14) + 60); // kept with the start of what follows
      if (level === 2 && y < PAGE_H - MARGIN) y -= 10;
      for (const line of lines) {
        y -= size * LEADING;
        drawLine(line, MARGIN, y + size * 0.3, size);
      }
      if (level === 2) {
        page.drawLine({
          start: { x: MARGIN, y: y - 2 },
          end: { x: MARGIN + width, y: y - 2 },
          thickness: 0.5,
          color: INK.rule,
        });
        y -= 6;
      }
    },
    paragraph(runs, o = {}) {
      const size = o.size ?? 9.5;
      const indent = o.indent ?? 0;
      const list = typeof runs === 'string' ? [{ text: runs }] : runs;
      const lh = size * LEADING;
      for (const line of wrap(list, size, width - indent, o.color ?? INK.text)) {
        ensure(lh);
        y -= lh;
        drawLine(line, MARGIN + indent, y + size * 0.3, size);
      }
      y -= o.after ?? 4;
    },
    table(columns, rows, o = {}) {
      const size = o.size ?? 8.5;
      const lh = size * LEADING;
      const total = columns.reduce((n, c) => n + c.width, 0);
      const widths = columns.map((c) => (c.width / total) * width);
      const drawRow = (cells: Cell[], head: boolean) => {
        const laid: { lines: Piece[][]; x: number; w: number; align: 'left' | 'right' }[] = [];
        let col = 0;
        let x = MARGIN;
        for (const cell of cells) {
          const c = typeof cell === 'string' ? { text: cell } : cell;
          const span = Math.max(1, Math.min(c.span ?? 1, columns.length - col));
          const w = widths.slice(col, col + span).reduce((a, b) => a + b, 0);
          const align = span > 1 ? 'left' : (columns[col]!.align ?? 'left');
          laid.push({
            lines: wrap([{ ...c, bold: c.bold || head }], size, w - 2 * PAD, INK.text),
            x,
            w,
            align,
          });
          x += w;
          col += span;
        }
        const h = Math.max(...laid.map((l) => l.lines.length)) * lh + 2 * PAD;
        return { laid, h };
      };
      const paint = (row: ReturnType<typeof drawRow>, head: boolean) => {
        for (const cell of row.laid) {
          page.drawRectangle({
            x: cell.x,
            y: y - row.h,
            width: cell.w,
            height: row.h,
            borderColor: INK.rule,
            borderWidth: 0.5,
            ...(head ? { color: INK.head } : {}),
          });
          cell.lines.forEach((line, i) => {
            const tx =
              cell.align === 'right' ? cell.x + cell.w - PAD - lineWidth(line) : cell.x + PAD;
            drawLine(line, tx, y - PAD - (i + 1) * lh + size * 0.35, size);
          });
        }
        y -= row.h;
      };
      const head = drawRow(
        columns.map((c) => c.title),
        true,
      );
      ensure(head.h + lh + 2 * PAD); // the head with at least one row
      paint(head, true);
      for (const cells of rows) {
        const row = drawRow(cells, false);
        if (y - row.h < BOTTOM) {
          newPage();
          paint(head, true);
        }
        paint(row, false);
      }
      y -= 6;
    },
    images(items, o) {
      const gap = 8;
      const cw = (width - gap * (o.columns - 1)) / o.columns;
      for (let i = 0; i < items.length; i += o.columns) {
        const row = items.slice(i, i + o.columns).map((it) => {
          // CSS pixels of the image at 0.75 pt each, never wider than its column.
          const s = Math.min(
            Math.min(cw, o.maxWidth ?? cw) / it.image.width,
            (o.maxHeight ?? Infinity) / it.image.height,
          );
          const caption = it.caption ? wrap([{ text: it.caption }], 7.5, cw, INK.muted) : [];
          return { ...it, w: it.image.width * s, h: it.image.height * s, caption };
        });
        const h = Math.max(...row.map((r) => r.h + r.caption.length * 7.5 * LEADING));
        ensure(h + 4);
        row.forEach((r, j) => {
          const x = MARGIN + j * (cw + gap);
          page.drawImage(r.image, { x, y: y - r.h, width: r.w, height: r.h });
          r.caption.forEach((line, k) =>
            drawLine(line, x, y - r.h - (k + 1) * 7.5 * LEADING + 2, 7.5),
          );
        });
        y -= h + 8;
      }
    },
    finish(footer) {
      const pages = doc.getPages();
      pages.forEach((p, i) => {
        const text = clean(footer(i + 1, pages.length));
        note(fonts.regular, text);
        p.drawText(text, {
          x: MARGIN,
          y: MARGIN - 12,
          size: 7,
          font: fonts.regular,
          color: INK.muted,
        });
      });
    },
  };
  return flow;
}
