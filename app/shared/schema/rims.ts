/**
 * The rims an ASD closure is planned by, and the landmarks that give their directions: ids,
 * the echocardiographers' names, the manifest's landmark names and a placed landmark's shape
 * (the document's `plan.landmarks` field, schema/fields.ts). A rim runs in the en-face septal
 * plane from the defect's edge towards its structure, to where the septum ends. Pure.
 */
import type { V3 } from '../math/vec3.ts';

export const RIMS = [
  { id: 'aorta', name: 'Aortic', landmark: 'the aortic root' },
  { id: 'svc', name: 'SVC', landmark: 'the superior vena cava’s orifice' },
  { id: 'ivc', name: 'IVC', landmark: 'the inferior vena cava’s orifice' },
  { id: 'avValves', name: 'AV valves', landmark: 'the atrioventricular valves (mitral annulus)' },
  { id: 'posterior', name: 'Posterior', landmark: 'the posterior atrial wall' },
] as const;
export type RimId = (typeof RIMS)[number]['id'];
export const RIM_IDS: readonly RimId[] = RIMS.map((r) => r.id);
/** The manifest's landmark name for a rim's direction (schema: lower case, digits, space, - _). */
export const rimLandmarkName = (id: RimId) =>
  `rim-${id.replace(/[A-Z]/g, (c) => '-' + c.toLowerCase())}`;
export function rimOfLandmark(name: string): RimId | null {
  return RIM_IDS.find((id) => rimLandmarkName(id) === name) ?? null;
}

/** A landmark placed at one MR phase (world mm). */
export interface PlacedLandmark {
  phase: number;
  world: V3;
}
export type RimLandmarks = Partial<Record<RimId, PlacedLandmark>>;
