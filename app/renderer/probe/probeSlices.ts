/**
 * The probe's slice-view and standard-view hooks (probe.ts installs them): each pane's plane and
 * rectangle, the GPU's slice against the CPU's float64 trilinear samples of the same data, the
 * crosshair, the standard views and the anatomy they are built from; the closure plan.
 */
import * as Y from 'yjs';
import type { V3 } from '../../shared/math/vec3.ts';
import { sampleTrilinear } from '../../shared/render/cpuRaycast.ts';
import { worldToTex } from '../../shared/render/volumeGeometry.ts';
import type { RunningApp } from './runningApp.ts';
import type { AtriumProbe, ProbePane } from './probeTypes.ts';
import { MASK_OUTLINE } from '../gpu/sliceRenderer.ts';

/** The slice views and the standard views. */
export function sliceHooks(app: RunningApp): Partial<AtriumProbe> {
  const { slices, views, residency } = app;
  const { projection: pj } = app.ctx;
  const PANES: ProbePane[] = ['axial', 'coronal', 'sagittal', 'oblique'];
  const sliceCheck: AtriumProbe['sliceCheck'] = (pane, masks) => {
    const img = slices.image(pane, masks);
    const pl = slices.plane(pane);
    if (!img || !pl) return null;
    const { width: w, height: h, rgba } = img;
    const g = residency.mrGrid;
    const lay = residency.mrLayout;
    const m = worldToTex(g);
    const f = pj.frame.mr;
    const a = residency.mrData[f.k0]!,
      b = residency.mrData[f.k1]!;
    const { window: W, level: L } = slices.look;
    const gpu: number[] = [],
      cpu: number[] = [];
    const outline: Record<string, number> = Object.fromEntries(MASK_OUTLINE.map((o) => [o.id, 0]));
    for (let y = 0; y < h; y++)
      for (let x = 0; x < w; x++) {
        const i = 4 * (y * w + x);
        gpu.push(rgba[i]!);
        for (const o of MASK_OUTLINE) {
          const c = o.rgb.map((v) => Math.round(v * 255));
          if (
            Math.abs(rgba[i]! - c[0]!) +
              Math.abs(rgba[i + 1]! - c[1]!) +
              Math.abs(rgba[i + 2]! - c[2]!) <=
            3
          )
            outline[o.id]!++;
        }
        const sx = ((x + 0.5) / w) * 2 - 1,
          sy = 1 - ((y + 0.5) / h) * 2;
        const p = [0, 1, 2].map((k) => pl.origin[k]! + sx * pl.right[k]! + sy * pl.up[k]!);
        const t = [0, 1, 2].map(
          (r) => m[4 * r]! * p[0]! + m[4 * r + 1]! * p[1]! + m[4 * r + 2]! * p[2]! + m[4 * r + 3]!,
        ) as V3;
        if (t.some((v) => v < 0 || v > 1)) {
          cpu.push(Math.round(0.06 * 255));
          continue;
        }
        const v =
          sampleTrilinear(a, g.dims, t, lay.components, lay.texel.mr ?? 0) * (1 - f.frac) +
          sampleTrilinear(b, g.dims, t, lay.components, lay.texel.mr ?? 0) * f.frac;
        cpu.push(255 * Math.min(1, Math.max(0, (v - (L - W / 2)) / W)));
      }
    return { width: w, height: h, gpu, cpu, outline };
  };
  return {
    slices: () => ({
      open: slices.open,
      crosshair: slices.crosshair,
      drawn: slices.drawn,
      planes: Object.fromEntries(PANES.map((p) => [p, slices.plane(p)])) as ReturnType<
        AtriumProbe['slices']
      >['planes'],
      rects: Object.fromEntries(
        PANES.map((p) => {
          const r = document.querySelector(`canvas[data-pane="${p}"]`)!.getBoundingClientRect();
          return [p, { x: r.left, y: r.top, width: r.width, height: r.height }];
        }),
      ) as ReturnType<AtriumProbe['slices']>['rects'],
    }),
    sliceCheck,
    setCrosshair: (p) => slices.setCrosshair(p),
    standardView: (id) => views.go(id),
    anatomy: () => views.anatomy(),
  };
}

/** The closure plan and the device it places. */
export function planHooks(app: RunningApp): Partial<AtriumProbe> {
  const { projection: pj } = app.ctx;
  return {
    plan: () => {
      const { plan, fit } = app.plan.current();
      const p = app.plan.progress;
      return {
        done: p.done,
        total: p.total,
        error: p.error,
        phases:
          plan?.phases.map((ph) =>
            ph.ok
              ? {
                  ok: true,
                  center: ph.center,
                  normal: ph.normal,
                  maxDiameterMm: ph.maxDiameterMm,
                  minDiameterMm: ph.minDiameterMm,
                  rimsMm: ph.rimsMm,
                  ms: ph.ms,
                }
              : { ok: false, reason: ph.reason, ms: ph.ms },
          ) ?? null,
        largest: plan?.largest ?? null,
        rimSources: plan
          ? Object.fromEntries(Object.entries(plan.rims).map(([k, v]) => [k, v.source]))
          : null,
        warnings: fit?.warnings ?? [],
        suggestion: fit?.suggestion?.model ?? null,
      };
    },
    reportInput: () => app.report.input(),
    loadSession: (b64) => {
      const bin = atob(b64);
      const update = Uint8Array.from(bin, (c) => c.charCodeAt(0));
      // The session as it was kept: merged like any peer's update (the reader validates it).
      Y.applyUpdate(app.ctx.doc, update, 'snapshot');
    },
    device: () => {
      const s = pj.shown.occluder,
        d = pj.scene.occluder;
      return {
        shown: { position: [...s.position], rotation: [...s.rotation], visible: s.visible },
        stored: { position: [...d.position], rotation: [...d.rotation], frame: d.frame },
      };
    },
  };
}
