/**
 * The projection's side facing the viewer: what it is given, each only when it changed —
 * params, tables, occupancy — and the playback clock (the animator while playing, else the
 * paused phase), with a hook before each frame is bound (a device following the septum moves
 * there). sceneProjection.ts owns it.
 */
import type { MrGridLayout } from '../../shared/schema/channels.ts';
import { buildLutRows } from '../../shared/render/lut.ts';
import { presetPoints, type LutChoice, type LutPoint } from '../../shared/schema/lutPresets.ts';
import type { PrimaryImage } from '../../shared/schema/ctValues.ts';
import type { VolumeConfig, VolumeParams } from '../../shared/render/volumeParams.ts';
import { occupancyGrid } from '../../shared/render/occupancy.ts';
import {
  cycleTime,
  mrPhases,
  phasePosition,
  usPhases,
  type PhasePair,
  type Playback,
} from '../../shared/render/playback.ts';
import type { SceneState } from '../../shared/scene/sceneDoc.ts';
import { CHANNEL_IDS, type ChannelId } from '../../shared/schema/channels.ts';
import type { Residency } from '../gpu/residency.ts';
import type { Viewer } from '../gpu/viewer.ts';

/** The phases on screen and where in the R-R interval they are. */
export interface Frame {
  mr: PhasePair;
  us: PhasePair | null;
  /** Fraction of the R-R interval. */
  t: number;
}

export interface StudyTiming {
  mrTimes: readonly number[];
  usTimes: readonly number[];
  hasUs: boolean;
  /**
   * The ultrasound was aligned to the MR by a registration (false: the package says 'none' or
   * has none, and the ultrasound sits where it was scanned; the app warns).
   */
  usRegistered: boolean;
  /** The finest MR voxel spacing, mm (the quality presets are fractions of it). */
  minSpacingMm: number;
  /** How the study packs its MR grid's channels (which the shader's defines name). */
  mrLayout: MrGridLayout;
  /** The primary grid's scanner (and a CT's HU scale): its name, presets and slice window. */
  image: PrimaryImage;
}

/** The tables a projection chose: presets by channel, and the edited ones. */
export interface Tables {
  luts: LutChoice;
  /** The study's primary grid (a CT preset is placed through its scale). */
  image: PrimaryImage;
  customLuts: Partial<Record<ChannelId, LutPoint[]>>;
}
/** The control points a channel's table is drawn from (edited or its preset's). */
export const pointsOf = (t: Tables, id: ChannelId): readonly LutPoint[] =>
  t.customLuts[id] ?? presetPoints(id, t.luts[id], t.image);

/**
 * What the viewer is given, each only when it changed: params, tables, occupancy, and the
 * playback clock (the animator while playing, else the paused phase).
 */
export function createViewerSync(
  viewer: Viewer,
  timing: StudyTiming,
  now: () => number,
  beforeFrame: (f: Frame) => void,
) {
  const frameListeners = new Set<(f: Frame) => void>();
  let residency: Residency | null = null;
  let frame: Frame = { mr: { k0: 0, k1: 0, frac: 0 }, us: null, t: 0 };
  let lutRgba: Uint8Array = new Uint8Array(0);
  let keys = { params: '', luts: '', occupancy: '', playback: '' };
  let animating = false;
  let shown: SceneState | null = null;
  let config: VolumeConfig | null = null;
  const position = () => (shown ? phasePosition(shown.playback, now(), timing.mrTimes.length) : 0);
  /** The frame a phase position shows (pure). */
  function frameFor(pos: number, mode: Playback['mode'], interp: boolean): Frame {
    const mr = mrPhases(pos, timing.mrTimes.length, mode, interp);
    const t = cycleTime(mr, timing.mrTimes);
    return { mr, us: timing.hasUs ? usPhases(t, timing.usTimes, interp) : null, t };
  }
  function showPosition(pos: number) {
    if (!shown || !config) return;
    frame = frameFor(pos, shown.playback.mode, config.temporalInterpolation);
    beforeFrame(frame);
    viewer.setFrame(frame.mr, frame.us);
    for (const f of frameListeners) f(frame);
  }
  /** The frame a scene will show: its paused phase, or the clock's position while it plays. */
  const frameOf = (s: SceneState): Frame =>
    frameFor(
      s.playback.playing
        ? phasePosition(s.playback, now(), timing.mrTimes.length)
        : s.playback.phaseAtAnchor,
      s.playback.mode,
      s.render.interpolation,
    );
  function occupancy(force: boolean) {
    if (!residency || !config) return;
    const c = config.channels;
    const on = CHANNEL_IDS.map((id) => (c[id].visible && c[id].blend > 0 ? 1 : 0)).join('');
    const key = `${keys.luts}|${on}`;
    if (!force && key === keys.occupancy) return;
    keys.occupancy = key;
    viewer.setOccupancy(occupancyGrid(residency.mrRanges, residency.usRanges, lutRgba, c));
  }
  function playback() {
    const pb: Playback = shown!.playback;
    const key = JSON.stringify([pb, config!.temporalInterpolation]);
    const changed = key !== keys.playback;
    keys.playback = key;
    if (pb.playing !== animating)
      viewer.setAnimator(pb.playing ? () => showPosition(position()) : null);
    animating = pb.playing;
    // Paused: the phase is drawn again only when the record changed (other changes draw
    // through the params or the tables, and a change that alters nothing draws nothing).
    if (!pb.playing && changed) showPosition(pb.phaseAtAnchor);
  }
  /** The params to the viewer when they changed what is on screen. */
  function setParams(params: VolumeParams) {
    // A hidden device changes nothing on screen: its uniforms do not count, so a colleague
    // moving it (or a bench writing it) costs no frame here.
    const { occluder, ...volume } = params.uniforms;
    const seen = 'USE_OCCLUDER' in params.defines ? occluder : null;
    const pk = JSON.stringify([params.defines, volume, seen]);
    if (pk !== keys.params) viewer.setParams(params);
    keys.params = pk;
  }
  return {
    get frame() {
      return frame;
    },
    get lutRgba() {
      return lutRgba;
    },
    frameListeners,
    position,
    showPosition,
    frameOf,
    setParams,
    apply(s: SceneState, c: VolumeConfig, params: VolumeParams, tables: Tables) {
      shown = s;
      config = c;
      setParams(params);
      const lk = JSON.stringify([tables.luts, tables.customLuts]);
      if (lk !== keys.luts) {
        keys.luts = lk;
        const rows = Object.fromEntries(CHANNEL_IDS.map((id) => [id, pointsOf(tables, id)]));
        lutRgba = buildLutRows(rows as Record<ChannelId, readonly LutPoint[]>);
        if (residency) viewer.setLutRows(lutRgba);
      }
      if (!residency) return;
      occupancy(false);
      playback();
    },
    start(res: Residency, params: VolumeParams) {
      residency = res;
      viewer.setResidency(res);
      viewer.setParams(params); // the grid-dependent uniforms need the residency
      viewer.setLutRows(lutRgba);
      keys = { ...keys, occupancy: '', playback: '' };
      occupancy(true);
      playback();
    },
    rangesGrew: () => {
      occupancy(true);
      // The phase on screen may have been a stand-in (the nearest resident one): bind it again
      // now that more phases are resident, or a paused view keeps the stand-in.
      viewer.setFrame(frame.mr, frame.us);
    },
    dispose: () => viewer.setAnimator(null),
  };
}
