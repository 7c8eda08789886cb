/** Comments for tests and benches. */
import type { NewComment } from '../../app/shared/scene/commentsDoc.ts';

/** A comment as first posted: unsigned, on phase 0, at no point in the volume, no view, no parent. */
export const plainComment = (
  author: string,
  text: string,
  more: Partial<NewComment> = {},
): NewComment => ({
  author,
  text,
  time: 1,
  phase: 0,
  anchor: null,
  camera: null,
  parent: null,
  ...more,
});
