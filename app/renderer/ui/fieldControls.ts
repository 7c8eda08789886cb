/**
 * Controls bound to a scene field: their bounds come from the field table
 * (app/shared/schema/fields.ts) and carry its path in `data-field`, so a test can hold every
 * control to the table. A slider previews through the projection while it moves and commits to
 * the document at a low rate and on release.
 */
import { controlBounds, type NumberField } from '../../shared/schema/fields.ts';
import type { SceneState } from '../../shared/scene/sceneDoc.ts';
import type { AppContext } from '../context/appContext.ts';
import { assign, el } from '../dom/dom.ts';

export interface FieldSlider {
  root: HTMLLabelElement;
  input: HTMLInputElement;
  /** Show the projected value (unless the user is mid-drag). */
  refresh(): void;
}

/** An `<input>` with the field's bounds and path. */
export function fieldInput(
  type: 'range' | 'number',
  path: string,
  f: NumberField,
  value: number,
): HTMLInputElement {
  return el('input', { type, ...controlBounds(f), value: String(value), 'data-field': path });
}

export function fieldSlider(
  ctx: AppContext,
  o: {
    /** Commit key; previews are keyed by it too. */
    key: string;
    label: string;
    path: string;
    field: NumberField;
    get: (s: SceneState) => number;
    preview: (s: SceneState, v: number) => void;
    commit: (v: number) => void;
  },
): FieldSlider {
  const { projection: pj, commits } = ctx;
  const input = fieldInput('range', o.path, o.field, o.get(pj.shown));
  const write = (v: number) => {
    o.commit(v);
    pj.endPreview(o.key);
  };
  input.addEventListener('input', () => {
    const v = Number(input.value);
    pj.preview(o.key, (s) => o.preview(s, v));
    commits.soon(o.key, () => write(v));
  });
  input.addEventListener('change', () => commits.now(o.key, () => write(Number(input.value))));
  return {
    root: el('label', {}, o.label, input),
    input,
    refresh() {
      if (!commits.pending(o.key)) assign(input, 'value', String(o.get(pj.shown)));
    },
  };
}
