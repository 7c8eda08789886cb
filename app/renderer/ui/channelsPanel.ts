/**
 * The Channels section: for each channel of the study, show/hide, its lookup table (a preset
 * or an edited curve over the channel's histogram), blend and brightness. Every control writes
 * the document; what it shows comes from the projection. A CT study's primary channel is named
 * "CT" and lists the CT presets (the one shown: the projection's `preset`, which may be the CT
 * default while the document holds an MR name).
 */
import { lutPresetNames } from '../../shared/schema/lutPresets.ts';
import { channelFields } from '../../shared/schema/fields.ts';
import { setChannel } from '../../shared/scene/sceneDoc.ts';
import { channelName, CHANNELS, type ChannelId } from '../../shared/schema/channels.ts';
import type { AppContext, Panel } from '../context/appContext.ts';
import type { Residency } from '../gpu/residency.ts';
import { assign, checkbox, el, section, select } from '../dom/dom.ts';
import { fieldSlider } from './fieldControls.ts';
import { createLutEditor, type LutEditor } from './lutEditor.ts';

export interface ChannelsPanel extends Panel {
  /** Draw each channel's phase-0 histogram behind its curve. */
  setHistograms(res: Residency): void;
}

/** The lookup-table select's value while the table is an edited one. */
const EDITED = '(edited)';

export function createChannelsPanel(ctx: AppContext): ChannelsPanel {
  const { projection: pj, doc, me, commits } = ctx;
  const editors = new Map<ChannelId, LutEditor>();
  const refreshers: (() => void)[] = [];
  const { scanner } = ctx.timing.image;
  const primary = channelName('mr', scanner);
  const sections = CHANNELS.filter((c) => c.grid !== 'us' || ctx.timing.hasUs)
    .map((c) => ({ id: c.id, name: channelName(c.id, scanner) }))
    .map(({ id, name }) => {
      const f = channelFields(id);
      const s = () => pj.shown.channels[id];
      const write = (patch: Parameters<typeof setChannel>[2]) => setChannel(doc, id, patch, me);
      // A drag previews here and commits at the throttle's rate; release commits at once.
      const pointsKey = `channels.${id}.points`;
      const editor = createLutEditor(name, (pts, final) => {
        const commit = () => {
          write({ points: pts });
          pj.endPreview(pointsKey);
        };
        if (final) return commits.now(pointsKey, commit);
        pj.preview(pointsKey, (st) => void (st.channels[id].points = pts));
        commits.soon(pointsKey, commit);
      });
      editor.setPoints(pj.points(id));
      editors.set(id, editor);
      const show = checkbox(`Show ${name}`, s().visible, (v) => write({ visible: v }));
      // A preset replaces the edited table.
      const table = select(
        `${name} lookup table`,
        lutPresetNames(id, scanner),
        pj.preset(id),
        (v) => write({ lut: v, points: null }),
      );
      // An edited table is not the preset any more: the select says so (choosing the preset
      // again goes back to it).
      const edited = new Option('edited', EDITED, false, false);
      edited.disabled = true;
      table.input.add(edited);
      const slider = (k: 'blend' | 'brightness', label: string) =>
        fieldSlider(ctx, {
          key: `channels.${id}.${k}`,
          label: `${name} ${label}`,
          path: `channels.${id}.${k}`,
          field: f[k],
          get: (st) => st.channels[id][k],
          preview: (st, v) => (st.channels[id][k] = v),
          commit: (v) => write({ [k]: v }),
        });
      const blend = slider('blend', 'blend');
      const brightness = slider('brightness', 'brightness');
      let shownPoints = '';
      refreshers.push(() => {
        assign(show.input, 'checked', s().visible);
        assign(table.input, 'value', s().points ? EDITED : pj.preset(id));
        assign(edited, 'textContent', `edited (from ${pj.preset(id)})`);
        const key = JSON.stringify(pj.points(id));
        if (key !== shownPoints) editor.setPoints(pj.points(id));
        shownPoints = key;
        blend.refresh();
        brightness.refresh();
      });
      // An ultrasound placed as scanned, not aligned to the MR (or CT): said where it is shown.
      const unregistered =
        id === 'us' && !ctx.timing.usRegistered
          ? [
              el(
                'p',
                { class: 'warning', role: 'note', id: 'us-unregistered' },
                `Not registered to the ${primary}: this study’s ultrasound sits where it was scanned (its registration is “none”), so what it shows may be millimetres from the ${primary}’s anatomy. Import it with registration to align it.`,
              ),
            ]
          : [];
      return el(
        'fieldset',
        {},
        el('legend', {}, name),
        ...unregistered,
        show.root,
        table.root,
        editor.root,
        blend.root,
        brightness.root,
      );
    });
  const off = pj.on('change', () => refreshers.forEach((r) => r()));
  return {
    root: section('Channels', ...sections),
    setHistograms(res) {
      for (const [id, ed] of editors) ed.setHistogram(histogram(res, id));
    },
    dispose: off,
  };
}

/** 256-bin histogram of a channel at phase 0 (what the user shapes the table over). */
function histogram(r: Residency, id: ChannelId): Uint32Array | null {
  const h = new Uint32Array(256);
  const us = CHANNELS.find((c) => c.id === id)!.grid === 'us';
  const d = us ? r.usData[0] : r.mrData[0];
  const first = us ? 0 : r.mrLayout.texel[id];
  if (!d || first === undefined) return null; // a mask the study lacks has no histogram
  const stride = us ? 1 : r.mrLayout.components;
  for (let i = first; i < d.length; i += stride) h[d[i]!]!++;
  return h;
}
