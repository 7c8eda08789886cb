/**
 * What a slice pane draws over the GPU's slice, on its 2D canvas: the device's cross-section (the
 * CPU twin of its SDF, sampled on a 3-pixel grid and kept until the plane, the pane or the device
 * changes — not redone every frame the heart beats), the crosshair's traces, the caliper's points
 * near the plane with their line, and the orientation letters.
 */
import { dot, sub, type V3 } from '../../shared/math/vec3.ts';
import { occluderFromUniforms } from '../../shared/render/cpuRaycast.ts';
import type { VolumeParams } from '../../shared/render/volumeParams.ts';
import type { SlicePlane } from '../gpu/sliceRenderer.ts';

export type PanePlane = SlicePlane & { normal: V3 };
type Occluder = VolumeParams['uniforms']['occluder'];

/** The patient letter at the end of a screen axis (LPS: +x left, +y posterior, +z superior). */
export function letter(v: V3): string {
  const a = [0, 1, 2].sort((i, j) => Math.abs(v[j]!) - Math.abs(v[i]!))[0]!;
  return [v[0] > 0 ? 'L' : 'R', v[1] > 0 ? 'P' : 'A', v[2] > 0 ? 'S' : 'I'][a]!;
}

/** World → pane CSS pixels, and the distance from the plane. */
export function toPane(pl: PanePlane, w: number, h: number, p: V3) {
  const d = sub(p, pl.origin);
  const sx = dot(d, pl.right) / dot(pl.right, pl.right),
    sy = dot(d, pl.up) / dot(pl.up, pl.up);
  return { x: ((sx + 1) / 2) * w, y: ((1 - sy) / 2) * h, depth: dot(d, pl.normal) };
}

const CELL = 3;

/** The cells inside the device and those on its outline, for one plane and pane size. */
function deviceCells(o: Occluder, pl: PanePlane, w: number, h: number) {
  const inside: [number, number][] = [],
    edge: [number, number][] = [];
  // Only where the device's bound can reach: cheap rejection by its distance from the plane.
  if (Math.abs(dot(sub(o.uOccPos as V3, pl.origin), pl.normal)) > o.uOccBound)
    return { inside, edge };
  const sdf = occluderFromUniforms(o);
  const gw = Math.ceil(w / CELL) + 1,
    gh = Math.ceil(h / CELL) + 1;
  const v = new Float32Array(gw * gh);
  for (let j = 0; j < gh; j++)
    for (let i = 0; i < gw; i++) {
      const sx = ((i * CELL) / w) * 2 - 1,
        sy = 1 - ((j * CELL) / h) * 2;
      v[j * gw + i] = sdf(
        [0, 1, 2].map((k) => pl.origin[k]! + sx * pl.right[k]! + sy * pl.up[k]!) as V3,
      );
    }
  for (let j = 0; j + 1 < gh; j++)
    for (let i = 0; i + 1 < gw; i++) {
      const n = [
        v[j * gw + i]!,
        v[j * gw + i + 1]!,
        v[(j + 1) * gw + i]!,
        v[(j + 1) * gw + i + 1]!,
      ].filter((x) => x < 0).length;
      if (n === 4) inside.push([i, j]);
      else if (n > 0) edge.push([i, j]);
    }
  return { inside, edge };
}

/** One pane's device cross-section, recomputed only when what it depends on changes. */
export function createDeviceSection() {
  let key = '';
  let cells: ReturnType<typeof deviceCells> = { inside: [], edge: [] };
  return (g: CanvasRenderingContext2D, o: Occluder | null, pl: PanePlane, w: number, h: number) => {
    if (!o) return;
    const k = JSON.stringify([o, pl, w, h]);
    if (k !== key) [key, cells] = [k, deviceCells(o, pl, w, h)];
    g.fillStyle = 'rgba(150, 200, 255, 0.35)';
    for (const [i, j] of cells.inside) g.fillRect(i * CELL, j * CELL, CELL, CELL);
    g.fillStyle = '#cfe6ff';
    for (const [i, j] of cells.edge) g.fillRect(i * CELL, j * CELL, CELL, CELL);
  };
}

/** The crosshair's traces (the other slices) where the crosshair lies in this plane. */
export function drawCrosshair(
  g: CanvasRenderingContext2D,
  pl: PanePlane,
  w: number,
  h: number,
  p: V3,
  within: number,
) {
  const x = toPane(pl, w, h, p);
  if (Math.abs(x.depth) > within) return;
  g.strokeStyle = 'rgba(255, 255, 255, 0.55)';
  g.lineWidth = 1;
  g.beginPath();
  g.moveTo(x.x, 0);
  g.lineTo(x.x, h);
  g.moveTo(0, x.y);
  g.lineTo(w, x.y);
  g.stroke();
}

/** The caliper's points within 2 mm of the plane, and their line with its length. */
export function drawCaliper(
  g: CanvasRenderingContext2D,
  pl: PanePlane,
  w: number,
  h: number,
  points: readonly V3[],
  diameterMm: number | null,
) {
  const near = points.map((p) => toPane(pl, w, h, p)).filter((q) => Math.abs(q.depth) <= 2);
  g.strokeStyle = g.fillStyle = '#f5c542';
  g.lineWidth = 2;
  for (const q of near) {
    g.beginPath();
    g.arc(q.x, q.y, 4, 0, 2 * Math.PI);
    g.stroke();
  }
  if (near.length === 2 && diameterMm !== null) {
    g.beginPath();
    g.moveTo(near[0]!.x, near[0]!.y);
    g.lineTo(near[1]!.x, near[1]!.y);
    g.stroke();
    g.font = '12px system-ui';
    g.fillText(`${diameterMm.toFixed(1)} mm`, near[1]!.x + 6, near[1]!.y - 6);
  }
}

/** Orientation letters at the right and top edges, as every viewer marks them. */
export function drawLetters(g: CanvasRenderingContext2D, pl: PanePlane, w: number, h: number) {
  g.fillStyle = '#dde';
  g.font = '12px system-ui';
  g.fillText(letter(pl.right), w - 12, h / 2);
  g.fillText(letter(pl.up), w / 2 - 4, 13);
}
