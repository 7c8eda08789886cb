/**
 * The renderer is a projection of the scene document: these functions map the validated scene
 * onto the render configuration (the document-scope fields only; step, quality and
 * instrumentation stay session-local) and back into writer patches. Pure.
 */
import { sizeForWaist } from '../occluder/catalogue.ts';
import {
  effectivePreset,
  lutFieldNames,
  type LutChoice,
  type LutPoint,
} from '../schema/lutPresets.ts';
import { MR_IMAGE, type PrimaryImage } from '../schema/ctValues.ts';
import { CHANNEL_IDS, type ChannelId, type VolumeConfig } from '../render/volumeParams.ts';
import type { SceneState } from './sceneDoc.ts';

export interface Projected {
  /** The presets shown by channel: the document's, or the study's scanner's default for it. */
  luts: LutChoice;
  /** The study's primary grid, whose scale a CT preset is placed through. */
  image: PrimaryImage;
  /** Edited tables (control points) by channel; absent: the preset. */
  customLuts: Partial<Record<ChannelId, LutPoint[]>>;
  /** Values valid for the document but not for this study (an unknown preset name). */
  rejected: string[];
}

/**
 * Write the scene's document-scope fields into config; returns the tables to use. A preset name
 * of another scanner's (an MR name on a CT study) shows as this scanner's default, unwritten
 * and not rejected; a name no scanner has is rejected and shows `fallback`'s.
 */
export function projectScene(
  state: SceneState,
  config: VolumeConfig,
  fallback: LutChoice,
  image: PrimaryImage = MR_IMAGE,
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
    if (lutFieldNames(id).includes(s.lut))
      (luts as Record<string, string>)[id] = effectivePreset(id, s.lut, image.scanner);
    else {
      (luts as Record<string, string>)[id] = effectivePreset(id, fallback[id], image.scanner);
      rejected.push(`channels.${id}.lut`);
    }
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
  return { luts, image, customLuts, rejected };
}
