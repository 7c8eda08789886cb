/**
 * The plan report's input from the open session (`reportHtml` writes the page from it; the
 * DICOM export, preprocess/export/, writes its SR from the same input): the plan and fit as the Closure plan section has them,
 * the device as the document has it, the participants (this user and the peers present, with
 * the identity fingerprints of those who signed comments), the comment threads as verified, and
 * six device views — left-atrial en face, right-atrial en face, side — at end-diastole (phase 1)
 * and end-systole (the phase whose left-atrial mask is largest: the atria fill while the
 * ventricles eject), drawn by this page's own renderer. The views are drawn through a preview
 * (this window only: the document, the camera and the phase are put back after).
 */
import { quaternionToAxis } from '../../shared/occluder/pose.ts';
import { addScaled, dot, type V3 } from '../../shared/math/vec3.ts';
import { sizeForWaist } from '../../shared/occluder/catalogue.ts';
import { frameAt, qrotate, toFrame } from '../../shared/plan/track.ts';
import type { ReportInput } from '../../shared/plan/report.ts';
import { standardView } from '../../shared/render/anatomyAxes.ts';
import { gridBounds } from '../../shared/render/volumeGeometry.ts';
import { readPresence } from '../../shared/scene/presence.ts';
import type { Comment } from '../../shared/scene/sceneDoc.ts';
import { verifyComment } from '../../shared/trust/authorship.ts';
import { fingerprint } from '../../shared/trust/keys.ts';
import { fromB64url } from '../../shared/trust/bytes.ts';
import { nameHeldByAnother, nameHolders, type SignedName } from '../../shared/trust/nameBinding.ts';
import { cleanName } from '../../shared/schema/fields.ts';
import type { AppContext } from '../context/appContext.ts';
import { cameraOf, setCameraOf } from '../gpu/cameraView.ts';
import type { Residency } from '../gpu/residency.ts';
import type { CyclePlan } from '../../shared/plan/cycle.ts';
import type { FitReport } from '../../shared/plan/fit.ts';

export const REPORT_VIEWS = ['Left atrium en face', 'Right atrium en face', 'Side'] as const;

/** End-systole: the MR phase with the largest left-atrial (+ aorta) mask. */
export function endSystolePhase(res: Residency): number {
  let best = 0,
    most = -1;
  const { components, texel } = res.mrLayout;
  if (texel.laa === undefined) return 0;
  res.mrData.forEach((t, k) => {
    if (!t) return;
    let n = 0;
    for (let v = texel.laa!; v < t.length; v += components) if (t[v]! >= 128) n++;
    if (n > most) [best, most] = [k, n];
  });
  return best;
}

/** Draw the three device views at phase k; PNG data URLs. */
function drawViews(ctx: AppContext, res: Residency, plan: CyclePlan, k: number) {
  const { viewer, projection: pj } = ctx;
  const out: ReportInput['views'] = [];
  const frame = frameAt(plan.track!, { k0: k, k1: k, frac: 0 });
  const normal = qrotate(frame.rotation, [0, 0, 1]);
  const superior = qrotate(frame.rotation, [1, 0, 0]);
  const anterior = qrotate(frame.rotation, [0, 1, 0]);
  pj.preview('report.phase', (s) => {
    s.playback = { ...s.playback, playing: false, phaseAtAnchor: k };
  });
  const o = pj.shown.occluder;
  const center: V3 = o.visible ? [...o.position] : frame.center;
  const axis = o.visible ? quaternionToAxis(o.rotation) : normal;
  const septum = {
    normal: (dot(axis, normal) < 0 ? axis.map((x) => -x) : axis) as V3,
    center,
    from: 'device' as const,
  };
  const halfFov = (viewer.camera.fov * Math.PI) / 360;
  const distance = (0.3 * gridBounds(res.mrGrid).radius) / Math.sin(halfFov);
  const reach = sizeForWaist(o.waistMm).laDiscDiameterMm / 2 + 3;
  for (const label of REPORT_VIEWS) {
    let camera, clip: [number, number, number, number][];
    if (label === 'Side') {
      // Along the septal plane from anterior, head up: the discs either side of the septum.
      camera = { position: addScaled(center, anterior, distance), target: center, up: superior };
      const cut = addScaled(center, anterior, reach);
      clip = [[-anterior[0], -anterior[1], -anterior[2], dot(anterior, cut)]];
    } else {
      const v = standardView(
        label === REPORT_VIEWS[0] ? 'la-en-face' : 'ra-en-face',
        septum,
        null,
        { distance, cutMm: 6 },
      );
      if (typeof v === 'string') continue;
      camera = v.camera;
      clip = v.clipPlanes;
    }
    pj.preview('report.view', (s) => void (s.clipPlanes = clip));
    setCameraOf(viewer, { ...camera, fov: viewer.camera.fov });
    viewer.renderNow();
    out.push({ label, phase: k, png: viewer.renderer.domElement.toDataURL('image/jpeg', 0.92) });
  }
  return out;
}

/** Peers present listed by name in the report, at most (the rest as a count). */
export const MAX_PRESENT_LISTED = 24;

/**
 * The comments' authorship as the report states it: verified with the key's fingerprint (and,
 * where another key holds the author name in this document, which — nameBinding.ts), or
 * unsigned. A comment that does not verify is not in the report (the window does not show it).
 */
async function commentAuthorship(comments: Record<string, Comment>) {
  const out = new Map<string, { text: string; print: string | null; nameHolder: string | null }>();
  const verified: SignedName[] = [];
  const prints = new Map<string, string>();
  for (const [id, c] of Object.entries(comments)) {
    const a = await verifyComment(id, c);
    if (a === 'forged') continue;
    if (a === 'unsigned' || !c.authorKey) {
      out.set(id, { text: 'unverified (not signed)', print: null, nameHolder: null });
      continue;
    }
    if (!prints.has(c.authorKey))
      prints.set(c.authorKey, await fingerprint(fromB64url(c.authorKey)));
    verified.push({ id, author: c.author, authorKey: c.authorKey, time: c.time });
  }
  const holders = nameHolders(verified);
  for (const v of verified) {
    const print = prints.get(v.authorKey)!;
    const other = nameHeldByAnother(v, holders);
    const nameHolder = other ? prints.get(other)! : null;
    out.set(v.id, {
      text: `verified · key ${print}${nameHolder ? ` · not the ${cleanName(v.author)} of key ${nameHolder}` : ''}`,
      print,
      nameHolder,
    });
  }
  return out;
}

export async function buildReportInput(
  ctx: AppContext,
  res: Residency,
  plan: CyclePlan,
  fit: FitReport,
  study: { label: string; checksum: string; heartRateBpm: number },
  me: { name: string; fingerprint: string | null; role: string },
  /** The comments the window shows (commentsSection.ts); the document's, checked, without. */
  shownComments: Record<string, Comment> | null = null,
): Promise<ReportInput> {
  const { viewer, projection: pj, timing, session } = ctx;
  if (!plan.track) throw new Error('the plan has no measured septum: nothing to report');
  const es = endSystolePhase(res);
  const saved = cameraOf(viewer);
  let views: ReportInput['views'] = [];
  try {
    for (const k of es === 0 ? [0] : [0, es]) views = views.concat(drawViews(ctx, res, plan, k));
  } finally {
    pj.endPreview('report.');
    setCameraOf(viewer, saved);
    viewer.renderNow();
  }
  const o = pj.scene.occluder;
  const ed = frameAt(plan.track, { k0: 0, k1: 0, frac: 0 });
  pj.preview('report.phase', (s) => {
    s.playback = { ...s.playback, playing: false, phaseAtAnchor: 0 };
  });
  const world = {
    position: [...pj.shown.occluder.position] as V3,
    rotation: [...pj.shown.occluder.rotation],
  };
  pj.endPreview('report.');
  const size = sizeForWaist(o.waistMm);
  // Participants: this user, the peers present, and whoever signed a comment. A peer's
  // presence names it as it chose (not bound to a key): an editor's role is the write key's
  // (frames.ts keeps it only in signed presence), a viewer's name is marked as given; past
  // MAX_PRESENT_LISTED, a count.
  const participants = [me];
  const seen = new Set([me.name]);
  let unlisted = 0;
  for (const [id, st] of session.awareness.getStates()) {
    const p = readPresence(st);
    if (id === ctx.doc.clientID || !p || seen.has(p.user.name)) continue;
    if (participants.length > MAX_PRESENT_LISTED) {
      unlisted++;
      continue;
    }
    seen.add(p.user.name);
    participants.push({
      name: p.user.name,
      role: p.editor
        ? `editor, ${p.presenting ? 'presenting' : 'present'}`
        : 'viewer, present (name as given)',
      fingerprint: null,
    });
  }
  if (unlisted)
    participants.push({ name: `${unlisted} more present`, role: 'not listed', fingerprint: null });
  // The comments as the window shows them (each as its author last signed it), when given.
  const comments = shownComments ?? pj.scene.comments;
  const authorship = await commentAuthorship(comments);
  const threads: ReportInput['comments'] = [];
  const ids = Object.keys(comments)
    .filter((id) => authorship.has(id))
    .sort((a, b) => comments[a]!.time - comments[b]!.time);
  // Commenters by key, apart from the names presence gave (those are not bound to a key); a
  // second key under a name another key holds is listed, and named as such.
  const listedKeys = new Set(me.fingerprint ? [me.fingerprint] : []);
  for (const id of ids) {
    const c = comments[id]!;
    const w = authorship.get(id)!;
    if (w.print && !listedKeys.has(w.print)) {
      listedKeys.add(w.print);
      participants.push({
        name: c.author,
        role: w.nameHolder ? `commented (the name is key ${w.nameHolder}’s here)` : 'commented',
        fingerprint: w.print,
      });
    } else if (!w.print && !seen.has(c.author)) {
      seen.add(c.author);
      participants.push({ name: c.author, role: 'commented (unsigned)', fingerprint: null });
    }
    if (c.parent) continue;
    const replies = [];
    for (const rid of ids.filter((r) => comments[r]!.parent === id)) {
      const r = comments[rid]!;
      replies.push({
        author: r.author,
        verified: authorship.get(rid)!.text,
        time: new Date(r.time).toISOString(),
        text: r.status === 'deleted' ? '(deleted)' : r.text,
        status: r.status,
      });
    }
    threads.push({
      author: c.author,
      verified: w.text,
      time: new Date(c.time).toISOString(),
      phase: Math.round(c.phase),
      text: c.status === 'deleted' ? '(deleted)' : c.text,
      status: c.status,
      replies,
    });
  }
  return {
    generatedAt: new Date().toISOString(),
    app: 'Atrium',
    study: {
      label: study.label,
      checksum: study.checksum,
      mrPhases: timing.mrTimes.length,
      phaseTimes: timing.mrTimes,
      heartRateBpm: study.heartRateBpm,
      ...(timing.image.scanner === 'CT' ? { scanner: 'CT' as const } : {}),
    },
    participants,
    device: {
      model: size.model ?? `${size.waistDiameterMm} mm (between catalogue sizes)`,
      waistMm: size.waistDiameterMm,
      laDiscMm: size.laDiscDiameterMm,
      raDiscMm: size.raDiscDiameterMm,
      frame: o.frame,
      positionMm: world.position,
      axis: quaternionToAxis(world.rotation),
      offsetMm:
        o.frame === 'septum'
          ? o.position
          : toFrame(ed, {
              position: world.position,
              rotation: world.rotation as [number, number, number, number],
            }).position,
      cableAttached: o.cableAttached,
      visible: o.visible,
    },
    plan,
    fit,
    endDiastole: 0,
    endSystole: es,
    views,
    comments: threads,
  };
}
