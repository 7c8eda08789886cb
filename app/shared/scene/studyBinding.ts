/**
 * The study a shared document belongs to: the `study` map (`id`, `bytes`), written once by the
 * editor who starts the session (not undoable: it is outside the undo manager's maps). A window
 * refuses, whole, any remote update that binds the document to another study than the one it has
 * open, so no pose, pointer or anchor lands on the wrong dataset. Pure.
 */
import * as Y from 'yjs';
import { isStudyIdentity, type StudyIdentity } from '../study/identity.ts';

export const STUDY_MAP = 'study';

/** Bind the document to `study` unless it is bound already. */
export function bindStudy(doc: Y.Doc, study: StudyIdentity, origin: unknown): void {
  const m = doc.getMap(STUDY_MAP);
  if (m.has('id')) return;
  doc.transact(() => {
    m.set('id', study.id);
    m.set('bytes', study.bytes);
  }, origin);
}

/** The document's study, or null (unbound, or not a valid identity). */
export function readStudyBinding(doc: Y.Doc): StudyIdentity | null {
  const m = doc.getMap(STUDY_MAP);
  const v = { id: m.get('id'), bytes: m.get('bytes') };
  return isStudyIdentity(v) ? v : null;
}

/** The study ids an update binds the document to (usually none). Throws on a malformed update. */
export function studyIdsIn(update: Uint8Array): string[] {
  const ids: string[] = [];
  for (const s of Y.decodeUpdate(update).structs) {
    // In a decoded update a root type's item names its parent by the type's name.
    if (!(s instanceof Y.Item) || (s.parent as unknown) !== STUDY_MAP || s.parentSub !== 'id')
      continue;
    for (const v of s.content.getContent()) ids.push(String(v));
  }
  return ids;
}

/** Why an update must be refused by a window that has `openId` open, or null. */
export function refuseOtherStudy(update: Uint8Array, openId: string | null): string | null {
  if (!openId) return null;
  const other = studyIdsIn(update).find((id) => id !== openId);
  return other
    ? `update for another study (${other.slice(0, 12)}…; this window has ${openId.slice(0, 12)}… open)`
    : null;
}
