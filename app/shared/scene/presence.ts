/**
 * Presence (Awareness) fields: who is here, where each user points on the anatomy, each user's
 * camera (for "follow the presenter"), a device pose mid-drag. Never persisted. Remote states are
 * untrusted, so every field is read through a check; what fails is ignored.
 */
import { isCamera, MAX_NAME_CHARS, type CameraPose } from './sceneDoc.ts';
import { cleanName } from '../schema/fields.ts';
import { isV3, poseProblem, POSE_ROTATION_BOUND } from '../schema/valueChecks.ts';

export interface Presence {
  user: { name: string; color: string };
  /** The point the user's ray hits on the anatomy (world mm) and the phase it was hit at. */
  pointer: { p: [number, number, number]; phase: number } | null;
  camera: CameraPose | null;
  presenting: boolean;
  /**
   * The user holds the session's write key: an editor's role survives only in presence signed
   * by that key (frames.ts), so a viewer cannot claim it.
   */
  editor: boolean;
  /** The device pose while this user drags it (committed to the document on release). */
  drag: {
    position: [number, number, number];
    rotation: [number, number, number, number];
  } | null;
}

const finite = (v: unknown, lim: number): v is number =>
  typeof v === 'number' && Number.isFinite(v) && Math.abs(v) <= lim;

export const PALETTE = [
  '#e6194b',
  '#3cb44b',
  '#4363d8',
  '#f58231',
  '#911eb4',
  '#42d4f4',
  '#f032e6',
  '#bfef45',
];

/** The valid presence of a remote state, or null when it has no usable user field. */
export function readPresence(state: unknown): Presence | null {
  const s = state as Record<string, unknown> | null;
  if (!s || typeof s !== 'object') return null;
  const u = s.user as Record<string, unknown> | undefined;
  if (
    !u ||
    typeof u.name !== 'string' ||
    u.name.length === 0 ||
    u.name.length > MAX_NAME_CHARS ||
    typeof u.color !== 'string' ||
    !/^#[0-9a-fA-F]{6}$/.test(u.color)
  )
    return null;
  const ptr = s.pointer as Record<string, unknown> | null | undefined;
  const drag = s.drag as Record<string, unknown> | null | undefined;
  const name = cleanName(u.name);
  if (!name) return null;
  return {
    user: { name, color: u.color },
    pointer:
      ptr && isV3(ptr.p) && finite(ptr.phase, 256)
        ? { p: ptr.p as [number, number, number], phase: ptr.phase as number }
        : null,
    camera: isCamera(s.camera) ? (s.camera as CameraPose) : null,
    presenting: s.presenting === true,
    editor: s.role === 'editor',
    drag:
      drag && poseProblem(drag.position, drag.rotation, POSE_ROTATION_BOUND.presence) === null
        ? {
            position: drag.position as [number, number, number],
            rotation: drag.rotation as [number, number, number, number],
          }
        : null,
  };
}

/** The presence field naming an editor (set by the session, kept only in signed presence). */
export const ROLE_FIELD = 'role';
/** An editor's presence (the clock's candidates). */
export const isEditorState = (state: unknown): boolean =>
  !!state &&
  typeof state === 'object' &&
  (state as Record<string, unknown>)[ROLE_FIELD] === 'editor';
