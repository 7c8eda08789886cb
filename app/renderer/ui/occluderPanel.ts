/**
 * Occluder controls: show, catalogue size, continuous waist and φ, cable, position and axis,
 * reset. Clicking the device in the view selects it (hit-tested with the float64 SDF twin);
 * while selected, arrow keys nudge it in the view plane (Shift: along the view), [ ] tilt it.
 */
import { CATALOGUE, sizeForWaist } from '../../shared/occluder/catalogue.ts';
import { raymarchOccluder } from '../../shared/occluder/sdf.ts';
import { addScaled, cross, dot, normalize, type V3 } from '../../shared/math/vec3.ts';
import type { OccluderConfig } from '../../shared/render/volumeParams.ts';
import { OCCLUDER_FIELDS, type NumberField } from '../../shared/schema/fields.ts';
import type { SceneState } from '../../shared/scene/sceneDoc.ts';
import { poseProblem, POSE_ROTATION_BOUND, type Quat } from '../../shared/schema/valueChecks.ts';
import { axisToQuaternion, quaternionToAxis } from '../../shared/occluder/pose.ts';
import { assign, checkbox, el, section, select } from '../dom/dom.ts';
import { fieldInput } from './fieldControls.ts';

/** The device as the document holds it. */
export type Device = SceneState['occluder'];

export interface OccluderPanel {
  root: HTMLElement;
  /** Refresh the controls from the device shown (after a remote change or an undo). */
  sync(): void;
  readonly selected: boolean;
  /** Hit-test a world ray against the device (CPU twin); selects it on a hit. */
  pick(origin: V3, dir: V3): boolean;
  /** Handle a key while selected; true if used. */
  key(e: KeyboardEvent, right: V3, up: V3, forward: V3): boolean;
}

/**
 * `state` is the device shown (the projection's); every edit makes a new device from it and
 * hands it to `change` (which previews and commits it). The panel holds no device of its own.
 */
export function createOccluderPanel(
  state: () => Readonly<Device>,
  home: () => { position: V3; axis: V3 },
  change: (next: Device) => void,
  /** The device as it is traced (the render config's), for picking. */
  traced: () => Pick<OccluderConfig, 'visible' | 'pose' | 'shape'>,
  onSelect: (selected: boolean) => void = () => undefined,
): OccluderPanel {
  let selected = false;
  let o: Device = structuredClone(state());
  /** The device axis: local +z rotated into the world. */
  const axisOf = (): V3 => quaternionToAxis(o.rotation);
  const status = el('output', { 'aria-live': 'polite' }, 'Not selected');
  /**
   * Every pose edit goes through the document's pose check (with the writer's rotation bound: it
   * normalises), so the panel never hands on a pose the writer would refuse.
   */
  const poseOk = (position: V3, rotation: Quat) =>
    poseProblem(position, rotation, POSE_ROTATION_BOUND.written) === null;
  const setAxis = (a: V3) => {
    const q = axisToQuaternion(normalize(a));
    if (poseOk(o.position, q)) o.rotation = q;
  };
  /** Edit a copy of the device shown, then hand it on. */
  const edit = (f: (d: Device) => void) => {
    o = structuredClone(state());
    f(o);
    sync(false);
    change(o);
  };
  const show = checkbox('Show occluder', o.visible, (v) => edit((d) => (d.visible = v)));
  const model = select(
    'Catalogue size',
    ['custom', ...CATALOGUE.map((c) => c.model!)],
    sizeForWaist(o.waistMm).model ?? 'custom',
    (v) => {
      const c = CATALOGUE.find((x) => x.model === v);
      edit((d) => c && (d.waistMm = c.waistDiameterMm));
    },
  );
  const slider = (label: string, k: 'waistMm' | 'scale' | 'opacity', f: NumberField) => {
    const input = fieldInput('range', `occluder.${k}`, f, o[k]);
    input.addEventListener('input', () => edit((d) => (d[k] = Number(input.value))));
    return { root: el('label', {}, label, input), input };
  };
  const waist = slider('Waist diameter (mm)', 'waistMm', OCCLUDER_FIELDS.waistMm);
  const phi = slider('Size φ', 'scale', OCCLUDER_FIELDS.scale);
  const opacity = slider('Occluder opacity', 'opacity', OCCLUDER_FIELDS.opacity);
  const cable = el('button', { type: 'button' }, 'Detach cable');
  cable.addEventListener('click', () => edit((d) => (d.cableAttached = !d.cableAttached)));
  const coord = (label: string, i: 0 | 1 | 2) => {
    const input = el('input', { type: 'number', step: '0.5' });
    input.addEventListener('change', () => {
      const v = Number(input.value);
      edit((d) => {
        const p: V3 = [...d.position];
        p[i] = v;
        if (poseOk(p, d.rotation)) d.position = p;
      });
    });
    return { root: el('label', {}, label, input), input };
  };
  const xyz = [
    coord('Occluder x (mm)', 0),
    coord('Occluder y (mm)', 1),
    coord('Occluder z (mm)', 2),
  ];
  const angles = (axis = axisOf()) => ({
    tilt: (Math.acos(Math.max(-1, Math.min(1, axis[2]))) * 180) / Math.PI,
    azimuth: (Math.atan2(axis[1], axis[0]) * 180) / Math.PI,
  });
  const angleInput = (label: string, which: 'tilt' | 'azimuth') => {
    const input = el('input', { type: 'number', step: '1' });
    input.addEventListener('change', () => {
      const v = (Number(input.value) * Math.PI) / 180;
      edit(() => {
        if (!Number.isFinite(v)) return;
        const a = angles();
        const tilt = which === 'tilt' ? v : (a.tilt * Math.PI) / 180;
        const az = which === 'azimuth' ? v : (a.azimuth * Math.PI) / 180;
        setAxis([Math.sin(tilt) * Math.cos(az), Math.sin(tilt) * Math.sin(az), Math.cos(tilt)]);
      });
    });
    return { root: el('label', {}, label, input), input };
  };
  const tilt = angleInput('Occluder axis tilt (°)', 'tilt');
  const azimuth = angleInput('Occluder axis azimuth (°)', 'azimuth');
  const reset = el('button', { type: 'button' }, 'Reset occluder');
  reset.addEventListener('click', () =>
    edit((d) => {
      const h = home();
      if (poseOk(h.position, d.rotation)) d.position = [...h.position];
      d.scale = OCCLUDER_FIELDS.scale.default;
      setAxis(h.axis);
      d.cableAttached = OCCLUDER_FIELDS.cableAttached.default;
    }),
  );
  /** Show the device; from the projection unless an edit just made `o`. */
  function sync(fromState = true) {
    if (fromState) o = structuredClone(state());
    assign(show.input, 'checked', o.visible);
    assign(model.input, 'value', sizeForWaist(o.waistMm).model ?? 'custom');
    assign(waist.input, 'value', String(o.waistMm));
    assign(phi.input, 'value', String(o.scale));
    assign(opacity.input, 'value', String(o.opacity));
    assign(cable, 'textContent', o.cableAttached ? 'Detach cable' : 'Attach cable');
    xyz.forEach((c, i) => assign(c.input, 'value', o.position[i]!.toFixed(1)));
    const a = angles();
    assign(tilt.input, 'value', a.tilt.toFixed(0));
    assign(azimuth.input, 'value', a.azimuth.toFixed(0));
    assign(
      status,
      'textContent',
      selected
        ? 'Selected: arrows move, Shift+arrows along the view, [ ] tilt, Esc releases'
        : 'Not selected (click the device)',
    );
  }
  sync();
  const root = section(
    'Occluder',
    show.root,
    model.root,
    waist.root,
    phi.root,
    opacity.root,
    cable,
    ...xyz.map((c) => c.root),
    tilt.root,
    azimuth.root,
    reset,
    status,
  );
  return {
    root,
    sync,
    get selected() {
      return selected;
    },
    pick(origin, dir) {
      const d = traced();
      const hit = d.visible
        ? raymarchOccluder(origin, dir, 0, 1e5, d.pose, d.shape, 256, 0.01, 0)
        : null;
      selected = !!hit;
      sync();
      onSelect(selected);
      return selected;
    },
    key(e, right, up, forward) {
      if (!selected) return false;
      o = structuredClone(state());
      const step = 0.5;
      const move = (v: V3, k: number) => {
        const p = addScaled(o.position, v, k);
        if (poseOk(p, o.rotation)) o.position = p;
      };
      if (e.key === 'Escape') {
        // Releasing the device changes nothing shared: no write, so no undo step.
        selected = false;
        onSelect(false);
        sync();
        return true;
      } else if (e.key === 'ArrowLeft') move(right, -step);
      else if (e.key === 'ArrowRight') move(right, step);
      else if (e.key === 'ArrowUp') move(e.shiftKey ? forward : up, step);
      else if (e.key === 'ArrowDown') move(e.shiftKey ? forward : up, -step);
      else if (e.key === '[' || e.key === ']') {
        // Tilt about the view's right axis by 2°.
        const a = ((e.key === '[' ? -2 : 2) * Math.PI) / 180;
        const c = Math.cos(a),
          s = Math.sin(a);
        const k = right,
          v = axisOf();
        const kv = dot(k, v);
        const cr = cross(k, v);
        setAxis([
          v[0] * c + cr[0] * s + k[0] * kv * (1 - c),
          v[1] * c + cr[1] * s + k[1] * kv * (1 - c),
          v[2] * c + cr[2] * s + k[2] * kv * (1 - c),
        ]);
      } else return false;
      sync(false);
      change(o);
      return true;
    },
  };
}
