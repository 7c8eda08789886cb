/**
 * The volume shader's variants: every on/off switch by its #define, the switches of which at most
 * one is on, the define set of one variant, and the key under which equal define sets share one
 * compiled program. volumeMaterialParams (volumeParams.ts) emits switches only through
 * `variantDefines`; tests/e2e/shaderVariants.test.ts compiles them.
 */
import {
  CHANNELS,
  channelLayoutDefines,
  channelMacro,
  FULL_MR_GRID,
  type MrGridLayout,
} from '../schema/channels.ts';

/**
 * Every on/off switch of the volume shader, by its #define. volumeMaterialParams emits switches
 * only through `variantDefines`, and the shader-variant test enumerates this list, so a new
 * switch cannot go uncompiled.
 */
export const SHADER_SWITCHES = [
  ...CHANNELS.map((c) => channelMacro('CH', c.id)),
  'USE_SHADING',
  'USE_TEMPORAL_INTERP',
  'USE_JITTER',
  'USE_SKIPPING',
  'USE_OCCLUDER',
  'USE_FORWARD_GRADIENT',
  'USE_GRADIENT_TEXTURE',
  'COUNT_FETCHES',
] as const;
export type ShaderSwitch = (typeof SHADER_SWITCHES)[number];

/** Switches of which volumeMaterialParams emits at most one (one config field chooses). */
export const EXCLUSIVE_SWITCHES: readonly (readonly ShaderSwitch[])[] = [
  ['USE_FORWARD_GRADIENT', 'USE_GRADIENT_TEXTURE'],
];

/** The full define set of one variant: its switches, the clip-plane count, the channel layout. */
export function variantDefines(
  on: Iterable<ShaderSwitch>,
  clipPlanes: number,
  layout: MrGridLayout = FULL_MR_GRID,
): Record<string, string> {
  const d: Record<string, string> = channelLayoutDefines(layout);
  for (const k of on) d[k] = '';
  d.NUM_CLIP_PLANES = String(clipPlanes);
  return d;
}

/** Stable key of a define set: equal keys share one compiled program. */
export function definesKey(defines: Record<string, string>): string {
  return Object.keys(defines)
    .sort()
    .map((k) => (defines[k] ? `${k}=${defines[k]}` : k))
    .join(';');
}
