/** Which top-level maps of the scene document a transaction changed (to skip work that a change
 * elsewhere cannot affect: a comment does not re-render, a device move does not redraw comments). */
import type * as Y from 'yjs';

export function changedRoots(doc: Y.Doc, tr: Y.Transaction): Set<string> {
  const names = new Map<unknown, string>();
  doc.share.forEach((type, name) => names.set(type, name));
  const out = new Set<string>();
  for (const t of tr.changed.keys()) {
    let x: { _item: { parent: unknown } | null } = t as never;
    while (x._item) x = x._item.parent as typeof x;
    const name = names.get(x);
    if (name) out.add(name);
  }
  return out;
}
