/**
 * Occluder controls: show, catalogue size, continuous waist and φ, cable, position and axis,
 * reset. Clicking the device in the view selects it (hit-tested with the float64 SDF twin);
 * while selected, arrow keys nudge it in the view plane (Shift: along the view), [ ] tilt it.
 */
import { CATALOGUE, sizeForWaist } from '../../shared/occluder/catalogue.ts';
import { raymarchOccluder, type V3 } from '../../shared/occluder/sdf.ts';
import type { OccluderConfig } from '../../shared/render/volumeParams.ts';
import { checkbox, el, range, section, select } from './dom.ts';

export interface OccluderPanel {
  root: HTMLElement;
  /** Refresh the controls from the config (after a reset or a programmatic change). */
  sync(): void;
  readonly selected: boolean;
  /** Hit-test a world ray against the device (CPU twin); selects it on a hit. */
  pick(origin: V3, dir: V3): boolean;
  /** Handle a key while selected; true if used. */
  key(e: KeyboardEvent, right: V3, up: V3, forward: V3): boolean;
}

/** Quaternion turning local +z onto the unit axis a. */
export function axisToQuaternion(a: V3): [number, number, number, number] {
  const dot = a[2];
  if (dot < -0.999999) return [1, 0, 0, 0];
  const q: [number, number, number, number] = [-a[1], a[0], 0, 1 + dot]; // cross(z, a), 1 + z·a
  const l = Math.hypot(...q);
  return [q[0] / l, q[1] / l, q[2] / l, q[3] / l];
}

export function createOccluderPanel(
  o: OccluderConfig,
  home: () => { position: V3; axis: V3 },
  onChange: () => void,
  onSelect: (selected: boolean) => void = () => undefined,
): OccluderPanel {
  let selected = false;
  /** The device axis: local +z rotated into the world. */
  const axisOf = (): V3 => {
    const [x, y, z, w] = o.pose.rotation;
    return [2 * (x * z + y * w), 2 * (y * z - x * w), 1 - 2 * (x * x + y * y)];
  };
  const status = el('output', { 'aria-live': 'polite' }, 'Not selected');
  const setAxis = (a: V3) => {
    const l = Math.hypot(...a);
    o.pose.rotation = axisToQuaternion([a[0] / l, a[1] / l, a[2] / l]);
  };
  const changed = () => {
    sync();
    onChange();
  };
  const show = checkbox('Show occluder', o.visible, (v) => ((o.visible = v), changed()));
  const model = select(
    'Catalogue size',
    ['custom', ...CATALOGUE.map((c) => c.model!)],
    o.shape.size.model ?? 'custom',
    (v) => {
      const c = CATALOGUE.find((x) => x.model === v);
      if (c) o.shape.size = c;
      changed();
    },
  );
  const waist = range(
    'Waist diameter (mm)',
    4,
    38,
    0.5,
    o.shape.size.waistDiameterMm,
    (v) => ((o.shape.size = sizeForWaist(v)), changed()),
  );
  const phi = range('Size φ', 0, 1.5, 0.01, o.pose.scale, (v) => ((o.pose.scale = v), changed()));
  const opacity = range(
    'Occluder opacity',
    0,
    1,
    0.05,
    o.opacity,
    (v) => ((o.opacity = v), changed()),
  );
  const cable = el('button', { type: 'button' }, 'Detach cable');
  cable.addEventListener(
    'click',
    () => ((o.shape.cableAttached = !o.shape.cableAttached), changed()),
  );
  const coord = (label: string, i: 0 | 1 | 2) => {
    const input = el('input', { type: 'number', step: '0.5' });
    input.addEventListener('change', () => {
      const v = Number(input.value);
      if (Number.isFinite(v) && Math.abs(v) < 1e6) o.pose.position[i] = v;
      changed();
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
      if (!Number.isFinite(v)) return changed();
      const a = angles();
      const tilt = which === 'tilt' ? v : (a.tilt * Math.PI) / 180;
      const az = which === 'azimuth' ? v : (a.azimuth * Math.PI) / 180;
      setAxis([Math.sin(tilt) * Math.cos(az), Math.sin(tilt) * Math.sin(az), Math.cos(tilt)]);
      changed();
    });
    return { root: el('label', {}, label, input), input };
  };
  const tilt = angleInput('Occluder axis tilt (°)', 'tilt');
  const azimuth = angleInput('Occluder axis azimuth (°)', 'azimuth');
  const reset = el('button', { type: 'button' }, 'Reset occluder');
  reset.addEventListener('click', () => {
    const h = home();
    o.pose.position = [...h.position];
    o.pose.scale = 1;
    setAxis(h.axis);
    o.shape.cableAttached = true;
    changed();
  });
  function sync() {
    show.input.checked = o.visible;
    model.input.value = o.shape.size.model ?? 'custom';
    waist.input.value = String(o.shape.size.waistDiameterMm);
    phi.input.value = String(o.pose.scale);
    cable.textContent = o.shape.cableAttached ? 'Detach cable' : 'Attach cable';
    xyz.forEach((c, i) => (c.input.value = o.pose.position[i]!.toFixed(1)));
    const a = angles();
    tilt.input.value = a.tilt.toFixed(0);
    azimuth.input.value = a.azimuth.toFixed(0);
    status.textContent = selected
      ? 'Selected: arrows move, Shift+arrows along the view, [ ] tilt, Esc releases'
      : 'Not selected (click the device)';
  }
  setAxis(home().axis);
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
      const hit = o.visible
        ? raymarchOccluder(origin, dir, 0, 1e5, o.pose, o.shape, 256, 0.01, 0)
        : null;
      selected = !!hit;
      sync();
      onSelect(selected);
      return selected;
    },
    key(e, right, up, forward) {
      if (!selected) return false;
      const step = 0.5;
      const move = (v: V3, k: number) => {
        o.pose.position = [
          o.pose.position[0] + v[0] * k,
          o.pose.position[1] + v[1] * k,
          o.pose.position[2] + v[2] * k,
        ];
      };
      if (e.key === 'Escape') {
        selected = false;
        onSelect(false);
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
        const kv = k[0] * v[0] + k[1] * v[1] + k[2] * v[2];
        const cr: V3 = [
          k[1] * v[2] - k[2] * v[1],
          k[2] * v[0] - k[0] * v[2],
          k[0] * v[1] - k[1] * v[0],
        ];
        setAxis([
          v[0] * c + cr[0] * s + k[0] * kv * (1 - c),
          v[1] * c + cr[1] * s + k[1] * kv * (1 - c),
          v[2] * c + cr[2] * s + k[2] * kv * (1 - c),
        ]);
      } else return false;
      changed();
      return true;
    },
  };
}
