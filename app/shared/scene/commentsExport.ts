/**
 * Comments as CSV (every cell quoted, spreadsheet formulas neutralised; the phase numbered as the
 * app shows it, from 1) or JSON (the document's values: phase from 0). Pure.
 */
export interface ExportedComment {
  id: string;
  author: string;
  text: string;
  time: number;
  phase: number;
  parent: string | null;
  anchor: [number, number, number] | null;
}

export function commentsToCsv(list: readonly ExportedComment[]): string {
  const cell = (v: unknown) => {
    const s = v === null || v === undefined ? '' : String(v);
    // A leading = + - @ would run as a formula in a spreadsheet: prefix a quote.
    return `"${(/^[=+\-@]/.test(s) ? `'${s}` : s).replace(/"/g, '""')}"`;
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
