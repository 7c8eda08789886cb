/**
 * The renderer is a projection of the scene document: these functions map the validated scene
 * onto the render configuration (the document-scope fields only; step, quality and
 * instrumentation stay session-local) and back into writer patches. Pure.
 */
import { sizeForWaist } from '../occluder/catalogue.ts';
import { lutPresetNames, type LutChoice, type LutPoint } from '../schema/lutPresets.ts';
import { CHANNEL_IDS, type ChannelId, type VolumeConfig } from '../render/volumeParams.ts';
import type { SceneState } from './sceneDoc.ts';

export interface Projected {
  luts: LutChoice;
  /** Edited tables (control points) by channel; absent: the preset. */
  customLuts: Partial<Record<ChannelId, LutPoint[]>>;
  /** Values valid for the document but not for this study (an unknown preset name). */
  rejected: string[];
}

/** Write the scene's document-scope fields into config; returns the tables to use. */
export function projectScene(
  state: SceneState,
  config: VolumeConfig,
  fallback: LutChoice,
): Projected {
  const luts = { ...fallback };
  const customLuts: Projected['customLuts'] = {};
  const rejected: string[] = [];
  for (const id of CHANNEL_IDS) {
    const s = state.channels[id];
    Object.assign(config.channels[id], {
      visible: s.visible,
      blend: s.blend,
      brightness: s.brightness,
    });
    if (lutPresetNames(id).includes(s.lut)) (luts as Record<string, string>)[id] = s.lut;
    else rejected.push(`channels.${id}.lut`);
    if (s.points) customLuts[id] = s.points.map((p) => ({ ...p }));
  }
  config.shading = state.render.shading;
  config.jitter = state.render.jitter;
  config.skipping = state.render.skipping;
  config.temporalInterpolation = state.render.interpolation;
  config.clipPlanes = state.clipPlanes.map((p) => [...p] as [number, number, number, number]);
  config.crop = {
    min: [...state.crop.min] as [number, number, number],
    max: [...state.crop.max] as [number, number, number],
  };
  const o = state.occluder;
  config.occluder.visible = o.visible;
  config.occluder.opacity = o.opacity;
  config.occluder.pose = {
    position: [...o.position] as [number, number, number],
    rotation: [...o.rotation] as [number, number, number, number],
    scale: o.scale,
  };
  if (config.occluder.shape.size.waistDiameterMm !== o.waistMm)
    config.occluder.shape.size = sizeForWaist(o.waistMm);
  config.occluder.shape.cableAttached = o.cableAttached;
  return { luts, customLuts, rejected };
}
