/**
 * Input on the 3D view and the page: a click selects the device (hit test with the CPU twin of
 * its SDF), places a caliper point, or picks the anatomy (the anchor of the next comment); the
 * pointer's anatomy point goes to presence; keys play, step, undo and redo, and nudge a
 * selected device.
 */
import * as THREE from 'three';
import type { V3 } from '../../shared/math/vec3.ts';
import type { AppContext } from '../context/appContext.ts';
import type { Residency } from '../gpu/residency.ts';
import { pickAt, shownBy } from '../gpu/referenceView.ts';
import type { DevicePanel } from './devicePanel.ts';
import type { PlaybackBar } from './playbackBar.ts';

export interface ViewportInput {
  /** The anatomy point of the last click, the anchor of the next comment. */
  readonly lastPick: V3 | null;
  /** Phases are resident: picking can trace them. */
  setResidency(res: Residency): void;
  /** The anatomy under a page point, or null (nothing resident yet, or no surface). */
  pick(clientX: number, clientY: number): V3 | null;
  /** A click's anatomy point (the slice views' crosshair follows it); returns the disposer. */
  onPick(fn: (p: V3) => void): () => void;
  /**
   * The pointer's anatomy point, throttled (for presence; with Shift held, the slice views'
   * crosshair follows it); returns the disposer.
   */
  onPointer(fn: (p: V3 | null, shift: boolean) => void): () => void;
  dispose(): void;
}

export function bindViewportInput(
  ctx: AppContext,
  parts: { device: DevicePanel; playback: PlaybackBar },
): ViewportInput {
  const { viewer, projection: pj, session } = ctx;
  const { device, playback } = parts;
  const canvas = viewer.renderer.domElement;
  let residency: Residency | null = null;
  const pointerListeners = new Set<(p: V3 | null, shift: boolean) => void>();
  const pickListeners = new Set<(p: V3) => void>();
  let shift = false;
  const pointer = (p: V3 | null) => pointerListeners.forEach((fn) => fn(p, shift));
  let lastPick: V3 | null = null;
  const pick = (x: number, y: number) =>
    residency ? pickAt(viewer, residency, shownBy(pj), x, y) : null;

  // A click that ends a drag (an orbit, a gizmo handle let go off the device) is no pick: it
  // would deselect the device or move the comment anchor.
  let downAt: [number, number] | null = null;
  const onDown = (e: PointerEvent) => void (downAt = [e.clientX, e.clientY]);
  const DRAG_PX = 4;
  const onClick = (e: MouseEvent) => {
    const dragged = downAt && Math.hypot(e.clientX - downAt[0], e.clientY - downAt[1]) > DRAG_PX;
    downAt = null;
    if (dragged) return;
    if (device.gizmoHasPointer()) return; // a gizmo handle, not a pick
    if (device.caliper.active && residency) {
      device.caliper.add(pick(e.clientX, e.clientY));
      viewer.requestRender();
      return;
    }
    const rect = canvas.getBoundingClientRect();
    const ndc = new THREE.Vector2(
      ((e.clientX - rect.left) / rect.width) * 2 - 1,
      -((e.clientY - rect.top) / rect.height) * 2 + 1,
    );
    const ray = new THREE.Raycaster();
    ray.setFromCamera(ndc, viewer.camera);
    if (!device.occluder.pick(ray.ray.origin.toArray() as V3, ray.ray.direction.toArray() as V3)) {
      const p = pick(e.clientX, e.clientY);
      if (p) pickListeners.forEach((fn) => fn(p));
      lastPick = p ?? lastPick;
    }
  };

  let pointerTimer: ReturnType<typeof setTimeout> | undefined;
  let pointerAt: [number, number] | null = null;
  const onMove = (e: PointerEvent) => {
    pointerAt = [e.clientX, e.clientY];
    shift = e.shiftKey;
    if (pointerTimer || e.buttons) return;
    pointerTimer = setTimeout(() => {
      pointerTimer = undefined;
      if (pointerAt) pointer(pick(...pointerAt));
    }, 60);
  };
  const onLeave = () => {
    pointerAt = null;
    pointer(null);
  };

  const onKey = (e: KeyboardEvent) => {
    const t = e.target as HTMLElement;
    const mod = e.ctrlKey || e.metaKey;
    // Undo and redo are the document's wherever focus is — after choosing a table in a select
    // or ticking a box, focus is still there — except in a text field, whose own undo edits it.
    if (mod && (e.key === 'z' || e.key === 'Z' || e.key === 'y')) {
      const text = t.closest(
        'textarea, [contenteditable], input:not([type=checkbox]):not([type=radio]):not([type=range]):not([type=button])',
      );
      if (text) return;
      e.preventDefault();
      ctx.commits.flush(); // a throttled edit still pending is part of what is undone
      if (e.key === 'y' || e.shiftKey) session.undo.redo();
      else session.undo.undo();
      return;
    }
    // Focus on a control (a table's point is a slider too): the keys are that control's.
    if (t.closest('input, select, textarea, button, [role=slider]')) return;
    const m = viewer.camera.matrixWorld;
    const column = (i: number) => new THREE.Vector3().setFromMatrixColumn(m, i);
    const forward = column(2).negate().toArray() as V3;
    if (device.occluder.key(e, column(0).toArray() as V3, column(1).toArray() as V3, forward)) {
      e.preventDefault();
      return;
    }
    if (e.key === ' ') {
      e.preventDefault();
      playback.setPlaying(!pj.shown.playback.playing);
    } else if (e.key === 'ArrowRight') playback.stepPhase(1);
    else if (e.key === 'ArrowLeft') playback.stepPhase(-1);
  };

  canvas.addEventListener('pointerdown', onDown, { capture: true });
  canvas.addEventListener('click', onClick);
  canvas.addEventListener('pointermove', onMove);
  canvas.addEventListener('pointerleave', onLeave);
  document.addEventListener('keydown', onKey);
  return {
    get lastPick() {
      return lastPick;
    },
    setResidency: (res) => void (residency = res),
    pick,
    onPick(fn) {
      pickListeners.add(fn);
      return () => void pickListeners.delete(fn);
    },
    onPointer(fn) {
      pointerListeners.add(fn);
      return () => void pointerListeners.delete(fn);
    },
    dispose() {
      clearTimeout(pointerTimer);
      canvas.removeEventListener('pointerdown', onDown, { capture: true });
      canvas.removeEventListener('click', onClick);
      canvas.removeEventListener('pointermove', onMove);
      canvas.removeEventListener('pointerleave', onLeave);
      document.removeEventListener('keydown', onKey);
    },
  };
}
