/**
 * The Rendering section: the quality preset (session scope: each window picks its own), the
 * shading, jitter and empty-space-skipping switches (document scope: everyone sees alike), and
 * Reset view.
 */
import { RENDER_FIELDS } from '../../shared/schema/fields.ts';
import { setRender } from '../../shared/scene/sceneDoc.ts';
import { QUALITY_PRESETS, type QualityPreset } from '../../shared/render/volumeParams.ts';
import type { AppContext, Panel } from '../context/appContext.ts';
import { assign, checkbox, el, section, select } from '../dom/dom.ts';

const LABELS: Partial<Record<keyof typeof RENDER_FIELDS, string>> = {
  shading: 'Shading',
  jitter: 'Jittered ray start',
  skipping: 'Empty-space skipping',
};

export function createRenderingPanel(ctx: AppContext): Panel {
  const { projection: pj, doc, me, viewer } = ctx;
  const quality = select('Quality', Object.keys(QUALITY_PRESETS), pj.session.quality, (v) =>
    pj.setSession({ quality: v as QualityPreset }),
  );
  const switches = (Object.keys(LABELS) as (keyof typeof RENDER_FIELDS)[]).map((k) => {
    const c = checkbox(LABELS[k]!, pj.shown.render[k], (v) => setRender(doc, { [k]: v }, me));
    return { k, c };
  });
  const reset = el('button', { type: 'button', id: 'reset-view' }, 'Reset view');
  reset.addEventListener('click', () => viewer.resetView());
  const off = pj.on('change', () => {
    for (const { k, c } of switches) assign(c.input, 'checked', pj.shown.render[k]);
  });
  return {
    root: section('Rendering', quality.root, ...switches.map((s) => s.c.root), reset),
    dispose: off,
  };
}
