/**
 * Comments as CSV (every cell quoted, spreadsheet formulas neutralised — a leading = + - @, tab or CR; the phase numbered as the
 * app shows it, from 1) or JSON (the document's values: phase from 0). Pure.
 */
import type { Comment } from '../schema/fields.ts';

/** What an export carries of a comment: its id and the fields a reader of the list needs. */
export type ExportedComment = { id: string } & Pick<
  Comment,
  'author' | 'text' | 'time' | 'phase' | 'parent' | 'anchor'
>;

export function commentsToCsv(list: readonly ExportedComment[]): string {
  const cell = (v: unknown) => {
    const s = v === null || v === undefined ? '' : String(v);
    // A leading = + - @ (after blanks too), tab or carriage return would run as a formula in a
    // spreadsheet (OWASP's CSV injection list): prefix a quote.
    return `"${(/^(?:[\t\r]|\s*[=+\-@])/.test(s) ? `'${s}` : s).replace(/"/g, '""')}"`;
  };
  const head = ['id', 'author', 'time', 'phase', 'parent', 'anchor', 'text'];
  return [
    head.join(','),
    ...list.map((c) =>
      [
        c.id,
        c.author,
        new Date(c.time).toISOString(),
        Math.floor(c.phase) + 1,
        c.parent,
        c.anchor?.join(' '),
        c.text,
      ]
        .map(cell)
        .join(','),
    ),
  ].join('\r\n');
}

export const commentsToJson = (list: readonly ExportedComment[]) => JSON.stringify(list, null, 2);
