/**
 * The Closure plan section: the defect through the cycle (its diameters plotted over the phases,
 * the phase on screen marked, the largest named), the en-face septal diagram with the rims at the
 * phase on screen, the fit warnings for the chosen device, the size suggestion, the device placed
 * in the defect and following the septum (or pinned in space), the rims' landmarks placed by a
 * click on the anatomy (shared in the document), the per-phase table, the plan report and the
 * actions beside it (Send Plan to PACS…, boot/sendPlanAction.ts).
 * The measurements are the planner's (plan/planClient.ts); this only shows and writes.
 */
import { checkFit, type FitReport } from '../../shared/plan/fit.ts';
import { cyclePlotSvg, septalDiagramSvg } from '../../shared/plan/figures.ts';
import type { CyclePlan } from '../../shared/plan/cycle.ts';
import { frameAt, toFrame } from '../../shared/plan/track.ts';
import { RIMS, type RimId } from '../../shared/schema/rims.ts';
import { channelName } from '../../shared/schema/channels.ts';
import { sizeForWaist } from '../../shared/occluder/catalogue.ts';
import type { V3 } from '../../shared/math/vec3.ts';
import { setOccluder, setPlan } from '../../shared/scene/sceneDoc.ts';
import type { AppContext, Panel } from '../context/appContext.ts';
import type { Planner } from '../plan/planClient.ts';
import type { Residency } from '../gpu/residency.ts';
import { checkbox, el, section, select } from '../dom/dom.ts';
import { f1, phaseRows, phaseTable, planSummary, warningItems } from './planTable.ts';

export interface PlanPanel extends Panel {
  /** A click on the anatomy: a landmark being placed takes it (true: consumed). */
  pick(p: V3): boolean;
  readonly progress: Planner['progress'];
  /** The plan and the fit for the device as the document has it. */
  current(): { plan: CyclePlan | null; fit: FitReport | null };
  onReport(fn: () => void): void;
  /** A line in the section's status (the report's failure). */
  say(text: string): void;
  /** Every MR phase is resident: measure the plan. */
  start(res: Residency): void;
  /**
   * An action beside Plan report (Send Plan to PACS…): its button in the same row, ready when
   * the plan is (told on every refresh), and what it shows under the row.
   */
  addAction(a: { button: HTMLButtonElement; below: HTMLElement; ready(on: boolean): void }): void;
}

export function createPlanPanel(ctx: AppContext, planner: Planner): PlanPanel {
  const { projection: pj, doc, me, timing } = ctx;
  const primary = channelName('mr', timing.image.scanner);
  const line = el(
    'output',
    { 'aria-live': 'polite', 'aria-label': 'Plan status' },
    'Waiting for every phase…',
  );
  const plot = el('div', {
    class: 'plan-plot',
    'aria-label': 'The defect’s diameters over the cycle',
  });
  const diagram = el('div', { class: 'plan-diagram', 'aria-label': 'En-face septal diagram' });
  const warnings = el('ul', { class: 'plan-warnings', 'aria-label': 'Fit warnings' });
  const suggestion = el('button', { type: 'button', disabled: '' }, 'Use the suggested size');
  const place = el('button', { type: 'button', disabled: '' }, 'Place the device in the defect');
  const follow = checkbox('Device follows the septum', false, (on) => setFollow(on));
  follow.input.disabled = true;
  const rimPick = select(
    'Landmark',
    RIMS.map((r) => r.name),
    RIMS[0].name,
    () => undefined,
  );
  const placeLandmark = el('button', { type: 'button' }, 'Place at the next click');
  const clearLandmarks = el('button', { type: 'button' }, 'Clear placed landmarks');
  const report = el('button', { type: 'button', disabled: '' }, 'Plan report');
  const { table, body: tableBody } = phaseTable();
  let placing: RimId | null = null;
  let fit: FitReport | null = null;
  let shownPhase = -1;
  const reportListeners = new Set<() => void>();
  const actions: { ready(on: boolean): void }[] = [];
  const actionRow = el('div', { class: 'row' }, report);

  const phaseOnScreen = () => {
    const f = pj.frame.mr;
    return f.frac < 0.5 ? f.k0 : f.k1;
  };
  /** The device's waist centre in each phase's septal frame (for the fit and the diagram). */
  const offset = (k: number): [number, number, number] => {
    const plan = planner.progress.plan;
    const o = pj.scene.occluder;
    if (o.frame === 'septum') return [...o.position];
    if (!plan?.track) return [0, 0, 0];
    return toFrame(frameAt(plan.track, { k0: k, k1: k, frac: 0 }), o).position;
  };

  function setFollow(on: boolean) {
    const o = pj.shown.occluder;
    const frame = on ? 'septum' : 'world';
    const stored = pj.toStored({ position: o.position, rotation: o.rotation }, frame);
    if (!stored) return;
    setOccluder(doc, { frame, ...stored }, me);
  }
  place.addEventListener('click', () => {
    const s = fit?.suggestion;
    setOccluder(
      doc,
      {
        visible: true,
        frame: 'septum',
        position: [0, 0, 0],
        rotation: [0, 0, 0, 1],
        ...(s && { waistMm: s.waistDiameterMm }),
      },
      me,
    );
  });
  suggestion.addEventListener('click', () => {
    if (fit?.suggestion) setOccluder(doc, { waistMm: fit.suggestion.waistDiameterMm }, me);
  });
  placeLandmark.addEventListener('click', () => {
    demand();
    placing = RIMS.find((r) => r.name === rimPick.input.value)!.id;
    line.value = `Click the ${RIMS.find((r) => r.id === placing)!.landmark} on the image…`;
  });
  clearLandmarks.addEventListener('click', () => setPlan(doc, { landmarks: {} }, me));
  report.addEventListener('click', () => reportListeners.forEach((f) => f()));

  function refresh() {
    const p = planner.progress;
    const plan = p.plan;
    if (p.error) line.value = `The plan could not be measured: ${p.error}`;
    else if (!plan)
      line.value = p.total
        ? `Measuring the defect… ${p.done}/${p.total} phases`
        : started
          ? 'Waiting for every phase…'
          : 'Measured when this section or the device is shown.';
    fit = plan ? checkFit(plan, pj.scene.occluder.waistMm, offset) : null;
    const ready = !!plan?.largest;
    for (const b of [suggestion, place, report]) b.disabled = !ready;
    for (const a of actions) a.ready(ready);
    follow.input.disabled = !ready;
    follow.input.checked = pj.scene.occluder.frame === 'septum';
    if (!plan) return;
    if (!placing) line.value = planSummary(plan, timing.mrTimes);
    suggestion.textContent = fit?.suggestion
      ? `Use the suggested size: ${fit.suggestion.model} (largest ${f1(plan.largest?.maxDiameterMm)} + 2 mm)`
      : 'No catalogue size fits';
    warnings.replaceChildren(...warningItems(fit));
    tableBody.replaceChildren(...phaseRows(plan, timing.mrTimes));
    drawFigures(true);
  }

  function drawFigures(force: boolean) {
    const plan = planner.progress.plan;
    const k = phaseOnScreen();
    if (!plan || (!force && k === shownPhase)) return;
    shownPhase = k;
    plot.innerHTML = cyclePlotSvg(plan, fit, k, { axis: `${primary} phase` });
    const o = pj.shown.occluder;
    const size = sizeForWaist(o.waistMm);
    diagram.innerHTML = septalDiagramSvg(
      plan,
      k,
      o.visible
        ? { offset: offset(k), waistMm: size.waistDiameterMm, laDiscMm: size.laDiscDiameterMm }
        : null,
    );
  }

  // Simulate only what the scene calls for: the plan is measured (a few seconds of a worker)
  // once this section is on screen, the device is shown or follows the septum (its pose needs
  // the septum's track), a landmark is being placed, or a report is asked for.
  let resident: Residency | null = null,
    started = false,
    onScreen = false;
  const wanted = () =>
    onScreen || pj.scene.occluder.visible || pj.scene.occluder.frame === 'septum';
  function demand() {
    if (!resident || started) return;
    started = true;
    planner.start(resident);
  }
  const observer =
    typeof IntersectionObserver === 'function'
      ? new IntersectionObserver((entries) => {
          onScreen = entries.some((e) => e.isIntersecting);
          if (onScreen) demand();
        })
      : null;
  const offPlan = planner.on(() => {
    if (planner.progress.plan) pj.setTrack(planner.progress.plan.track);
    refresh();
  });
  let lastKey = '';
  const offChange = pj.on('change', () => {
    if (wanted()) demand();
    planner.setLandmarks(pj.scene.plan.landmarks);
    const o = pj.scene.occluder;
    const key = JSON.stringify([o.waistMm, o.frame, o.position, o.rotation, o.visible]);
    if (key !== lastKey) {
      lastKey = key;
      refresh();
    }
  });
  const offFrame = pj.on('frame', () => drawFigures(false));
  const root = section(
    'Closure plan',
    line,
    plot,
    diagram,
    warnings,
    el('div', { class: 'row' }, place, suggestion),
    follow.root,
    el('div', { class: 'row' }, rimPick.root, placeLandmark, clearLandmarks),
    table,
    actionRow,
  );
  root.id = 'plan';
  observer?.observe(root);
  return {
    root,
    pick(p) {
      if (!placing) return false;
      const id = placing;
      placing = null;
      setPlan(
        doc,
        { landmarks: { ...pj.scene.plan.landmarks, [id]: { phase: phaseOnScreen(), world: p } } },
        me,
      );
      refresh();
      return true;
    },
    progress: planner.progress,
    current: () => ({ plan: planner.progress.plan, fit }),
    start(res) {
      resident = res;
      if (wanted()) demand();
    },
    say: (text) => void (line.value = text),
    onReport: (fn) => void reportListeners.add(fn),
    addAction(a) {
      actionRow.append(a.button);
      root.append(a.below);
      actions.push(a);
      a.ready(!report.disabled);
    },
    dispose() {
      observer?.disconnect();
      offPlan();
      offChange();
      offFrame();
      planner.dispose();
    },
  };
}
