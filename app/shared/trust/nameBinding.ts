/**
 * Names bound to keys, within one document (issue 33): a comment's author name is the author's
 * own choice, and its signature proves the key, not the name. So the first key to sign a
 * comment under a name — by the earliest such comment (time, then id), which every peer computes
 * alike from the same document — holds that name here; a comment another key signs under the
 * same name is shown as what it is: "not the Dr Able of key 78e9…". Names compare as people read
 * them: Unicode NFKC, case-folded, the characters that reorder or hide text dropped (cleanName),
 * runs of blanks as one.
 *
 * Pure; the comments panel and the report both ask it, so the report says what the window does.
 */
import { cleanName } from '../schema/fields.ts';

export interface SignedName {
  id: string;
  author: string;
  /** The verified author's key (base64url). */
  authorKey: string;
  time: number;
}

/** A name as two readers would compare it. */
export const nameKey = (name: string): string =>
  cleanName(name).normalize('NFKC').toLowerCase().replace(/\s+/g, ' ').trim();

/** Each name's holder in this document: the key of its earliest verified comment. */
export function nameHolders(signed: Iterable<SignedName>): Map<string, string> {
  const first = new Map<string, SignedName>();
  for (const c of signed) {
    const k = nameKey(c.author);
    if (!k) continue;
    const held = first.get(k);
    if (!held || c.time < held.time || (c.time === held.time && c.id < held.id)) first.set(k, c);
  }
  return new Map([...first].map(([k, c]) => [k, c.authorKey]));
}

/** The key that holds `c`'s author name when it is another key than `c`'s own; else null. */
export function nameHeldByAnother(
  c: Pick<SignedName, 'author' | 'authorKey'>,
  holders: ReadonlyMap<string, string>,
): string | null {
  const holder = holders.get(nameKey(c.author));
  return holder && holder !== c.authorKey ? holder : null;
}
