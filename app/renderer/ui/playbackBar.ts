/**
 * The playback bar: play/pause, heart rate, the phase slider and its label, cyclic or
 * ping-pong, temporal interpolation, the ECG strip. Playback is a clock in the document
 * ({playing, bpm, phaseAtAnchor, anchorTime, mode}): every peer computes the phase from it.
 */
import { HEART_RATE_BPM, isValid } from '../../shared/schema/fields.ts';
import { setRender, type SceneState } from '../../shared/scene/sceneDoc.ts';
import type { AppContext, Panel } from '../context/appContext.ts';
import { assign, checkbox, el, select } from '../dom/dom.ts';
import { createEcgStrip } from './ecgStrip.ts';
import { fieldInput } from './fieldControls.ts';

export interface PlaybackBar extends Panel {
  setPlaying(on: boolean): void;
  /** Pause and step the phase by ±n. */
  stepPhase(delta: number): void;
}

/** Builds the bar's controls into `bar` (the page's footer). */
export function createPlaybackBar(
  ctx: AppContext,
  bar: HTMLElement,
  ecgSamplesMv?: readonly number[],
): PlaybackBar {
  const { projection: pj, doc, me, session } = ctx;
  const n = ctx.timing.mrTimes.length;
  const pb = () => pj.shown.playback;
  const now = () => session.clock.now();
  const write = (patch: Partial<SceneState['playback']>) => ctx.playback.write(patch);
  const setPlaying = (on: boolean) => {
    const pos = pj.position();
    write({ playing: on, phaseAtAnchor: on ? pos : Math.floor(pos), anchorTime: now() });
  };
  const stepPhase = (delta: number) => {
    const k = Math.floor(pb().playing ? pj.position() : pb().phaseAtAnchor);
    write({ playing: false, phaseAtAnchor: (((k + delta) % n) + n) % n, anchorTime: now() });
  };

  const play = el('button', { type: 'button', 'aria-pressed': 'false' }, 'Play');
  play.addEventListener('click', () => setPlaying(!pb().playing));
  const bpm = fieldInput('number', 'playback.bpm', HEART_RATE_BPM, pb().bpm);
  // A heart rate out of range is refused and says why (the field keeps the shown rate).
  const bpmProblem = el('output', { id: 'bpm-problem', 'aria-live': 'assertive' }, '');
  bpmProblem.hidden = true; // takes no room in the bar (nor from the view) until it says something
  bpm.addEventListener('change', () => {
    const v = Number(bpm.value);
    if (!isValid(HEART_RATE_BPM, v)) {
      bpmProblem.textContent = `${bpm.value || 'That'} is not a heart rate here: ${HEART_RATE_BPM.min}–${HEART_RATE_BPM.max} bpm`;
      bpmProblem.hidden = false;
      return void (bpm.value = String(pb().bpm));
    }
    bpmProblem.textContent = '';
    bpmProblem.hidden = true;
    write({ phaseAtAnchor: pj.position(), anchorTime: now(), bpm: v });
  });
  const phase = el('input', { type: 'range', min: '0', max: String(n - 1), step: '1', value: '0' });
  phase.addEventListener('input', () =>
    write({ playing: false, phaseAtAnchor: Number(phase.value), anchorTime: now() }),
  );
  // The slider follows the beat, except under the user's pointer.
  let holding = false;
  phase.addEventListener('pointerdown', () => (holding = true));
  phase.addEventListener('pointerup', () => (holding = false));
  phase.addEventListener('pointercancel', () => (holding = false));
  const label = el('output', {}, '–');
  const mode = select('Playback mode', ['cyclic', 'pingpong'], pb().mode, (v) =>
    write({
      phaseAtAnchor: pj.position(),
      anchorTime: now(),
      mode: v as SceneState['playback']['mode'],
    }),
  );
  const interpolate = checkbox('Interpolate phases', pj.shown.render.interpolation, (v) =>
    setRender(doc, { interpolation: v }, me),
  );
  const ecg = createEcgStrip(ecgSamplesMv);
  // Look alone: this window's phase, clearly marked, one click back to the shared one.
  const alone = checkbox('Look alone', false, (v) => ctx.playback.setAlone(v));
  const aloneNote = el('output', { class: 'alone-note', 'aria-live': 'polite' }, '');
  const back = el('button', { type: 'button' }, 'Back to the shared phase');
  back.addEventListener('click', () => ctx.playback.setAlone(false));
  const aloneBox = el('span', { class: 'alone-box' }, aloneNote, back);
  aloneBox.hidden = true;
  const offAlone = ctx.playback.onAlone((on) => {
    assign(alone.input, 'checked', on);
    aloneBox.hidden = !on;
    bar.classList.toggle('alone', on);
    showAlone();
  });
  const showAlone = () => {
    if (!ctx.playback.alone) return;
    const shared = pj.scene.playback;
    const k = Math.floor(shared.playing ? pj.position() : shared.phaseAtAnchor) % n;
    assign(
      aloneNote,
      'textContent',
      `Looking alone: the others see ${shared.playing ? 'the heart beating' : `phase ${k + 1}`}`,
    );
  };

  const offChange = pj.on('change', () => {
    assign(play, 'textContent', pb().playing ? 'Pause' : 'Play');
    if (play.getAttribute('aria-pressed') !== String(pb().playing))
      play.setAttribute('aria-pressed', String(pb().playing));
    if (document.activeElement !== bpm) assign(bpm, 'value', String(pb().bpm));
    assign(mode.input, 'value', pb().mode);
    assign(interpolate.input, 'checked', pj.shown.render.interpolation);
    showAlone();
  });
  const offFrame = pj.on('frame', (f) => {
    ecg.setPhase(f.t);
    if (!holding) assign(phase, 'value', String(f.mr.k0));
    assign(label, 'textContent', `${f.mr.k0 + 1} / ${n} · ${Math.round(f.t * 100)} % R-R`);
  });
  bar.append(
    play,
    el('label', {}, 'Heart rate (bpm)', bpm),
    bpmProblem,
    el('label', {}, 'Phase', phase),
    label,
    mode.root,
    interpolate.root,
    alone.root,
    aloneBox,
    ecg.root,
  );
  return {
    root: bar,
    setPlaying,
    stepPhase,
    dispose() {
      offChange();
      offFrame();
      offAlone();
    },
  };
}
