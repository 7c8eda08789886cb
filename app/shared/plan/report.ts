/**
 * The plan report: one self-contained HTML page (styles inline, figures as inline SVG, the
 * device views as PNG data URLs) that a user can attach to the patient's record, and print to
 * PDF. Every value that came from a user or a peer (names, comments, the study's label) is
 * escaped. Pure: the page and the CLI build the input, this writes the text.
 */
import type { CyclePlan } from './cycle.ts';
import type { FitReport } from './fit.ts';
import { cyclePlotSvg, septalDiagramSvg } from './figures.ts';
import { DEFICIENT_RIM_MM } from './rims.ts';
import { RIMS } from '../schema/rims.ts';

export interface ReportInput {
  generatedAt: string;
  app: string;
  study: {
    label: string;
    /** The study's identity: the sha256 of its manifest. */
    checksum: string;
    mrPhases: number;
    phaseTimes: readonly number[];
    heartRateBpm: number;
  };
  participants: { name: string; role: string; fingerprint: string | null }[];
  device: {
    model: string;
    waistMm: number;
    laDiscMm: number;
    raDiscMm: number;
    frame: 'world' | 'septum';
    /** World position (mm) and axis at end-diastole. */
    positionMm: readonly number[];
    axis: readonly number[];
    /** The waist centre's offset from the defect's centre at end-diastole (superior, anterior, normal; mm). */
    offsetMm: readonly number[];
    cableAttached: boolean;
    visible: boolean;
  };
  plan: CyclePlan;
  fit: FitReport;
  endDiastole: number;
  endSystole: number;
  /** The app's own renders: label, phase, image data URL (JPEG, quality 0.92). */
  views: { label: string; phase: number; png: string }[];
  comments: {
    author: string;
    verified: string;
    time: string;
    phase: number;
    text: string;
    status: string;
    replies: { author: string; verified: string; time: string; text: string; status: string }[];
  }[];
}

const esc = (s: string) =>
  s.replace(
    /[<>&"']/g,
    (c) => ({ '<': '&lt;', '>': '&gt;', '&': '&amp;', '"': '&quot;', "'": '&#39;' })[c]!,
  );
const f1 = (v: number | null | undefined) => (v === null || v === undefined ? '–' : v.toFixed(1));
const vec = (v: readonly number[], d = 1) => `(${v.map((x) => x.toFixed(d)).join(', ')})`;

const STYLE = `
body{font:13px/1.45 -apple-system,'Segoe UI',Roboto,sans-serif;color:#212529;margin:24px auto;max-width:900px;padding:0 16px}
h1{font-size:20px;margin:0 0 4px}h2{font-size:15px;margin:22px 0 6px;border-bottom:1px solid #dee2e6;padding-bottom:2px}
table{border-collapse:collapse;margin:6px 0}td,th{border:1px solid #dee2e6;padding:2px 6px;text-align:right}
th{background:#f1f3f5}td.l,th.l{text-align:left}.deficient{color:#c92a2a;font-weight:600}
.danger{color:#c92a2a;font-weight:600}.caution{color:#a15c00}.muted{color:#6c757d}
.figs{display:flex;flex-wrap:wrap;gap:12px;align-items:flex-start}
.views{display:grid;grid-template-columns:repeat(3,1fr);gap:8px}.views figure{margin:0}
.views img{width:100%;border:1px solid #dee2e6;background:#000}figcaption{font-size:11px;color:#495057}
blockquote{margin:4px 0 4px 12px;padding-left:8px;border-left:3px solid #dee2e6}
@media print{body{margin:0}h2{break-after:avoid}.views,.figs,table{break-inside:avoid}}
`;

export function reportHtml(r: ReportInput): string {
  const { plan, fit } = r;
  const L = plan.largest;
  const rimHead = RIMS.map((x) => `<th>${esc(x.name)}</th>`).join('');
  const rows = plan.phases
    .map((p, k) => {
      const t = r.study.phaseTimes[k] ?? 0;
      const mark = k === r.endDiastole ? ' ED' : k === r.endSystole ? ' ES' : '';
      if (!p.ok)
        return `<tr><td>${k + 1}${mark}</td><td>${t.toFixed(2)}</td><td class="l" colspan="${3 + RIMS.length}">${esc(p.reason)}</td></tr>`;
      const rims = RIMS.map((x) => {
        const v = p.rimsMm[x.id];
        return `<td${v !== null && v < DEFICIENT_RIM_MM ? ' class="deficient"' : ''}>${f1(v)}</td>`;
      }).join('');
      return `<tr><td>${k + 1}${mark}</td><td>${t.toFixed(2)}</td><td>${f1(p.maxDiameterMm)}</td><td>${f1(p.minDiameterMm)}</td><td>${p.areaMm2.toFixed(0)}</td>${rims}<td>${f1(p.septalLengthMm)}</td></tr>`;
    })
    .join('');
  const sources = RIMS.map((x) => {
    const s = plan.rims[x.id];
    const from =
      s.source === 'placed'
        ? `a landmark placed at phase ${s.phase + 1}`
        : s.source === 'study'
          ? 'the study’s landmark'
          : 'the patient’s axes (no landmark)';
    return `<li>${esc(x.name)}: towards ${esc(x.landmark)}, from ${from}</li>`;
  }).join('');
  const device = r.device;
  const deviceSvg = (k: number) =>
    septalDiagramSvg(
      plan,
      k,
      device.visible
        ? {
            offset: device.offsetMm,
            waistMm: device.waistMm,
            laDiscMm: device.laDiscMm,
          }
        : null,
    );
  const warnings = fit.warnings.length
    ? `<ul>${fit.warnings.map((w) => `<li class="${w.severity}" data-warning="${w.id}">${esc(w.text)}</li>`).join('')}</ul>`
    : `<p>No fit warnings for the ${fit.size.waistDiameterMm} mm device.</p>`;
  const views = r.views.length
    ? `<div class="views">${r.views.map((v) => `<figure><img alt="${esc(v.label)}, phase ${v.phase + 1}" src="${esc(v.png)}"><figcaption>${esc(v.label)} · phase ${v.phase + 1}${v.phase === r.endDiastole ? ' (ED)' : v.phase === r.endSystole ? ' (ES)' : ''}</figcaption></figure>`).join('')}</div>`
    : '<p class="muted">No views were rendered.</p>';
  const comments = r.comments.length
    ? r.comments
        .map(
          (c) =>
            `<div class="thread"><p><b>${esc(c.author)}</b> <span class="muted">${esc(c.verified)} · ${esc(c.time)} · phase ${c.phase + 1}${c.status !== 'open' ? ` · ${esc(c.status)}` : ''}</span></p><blockquote>${esc(c.text)}</blockquote>${c.replies
              .map(
                (x) =>
                  `<blockquote><b>${esc(x.author)}</b> <span class="muted">${esc(x.verified)} · ${esc(x.time)}${x.status !== 'open' ? ` · ${esc(x.status)}` : ''}</span><br>${esc(x.text)}</blockquote>`,
              )
              .join('')}</div>`,
        )
        .join('')
    : '<p class="muted">No comments.</p>';
  const participants = r.participants
    .map(
      (p) =>
        `<tr><td class="l">${esc(p.name)}</td><td class="l">${esc(p.role)}</td><td class="l">${p.fingerprint ? esc(p.fingerprint) : '<span class="muted">–</span>'}</td></tr>`,
    )
    .join('');
  return `<!doctype html>
<html lang="en"><head><meta charset="utf-8"><title>ASD closure plan — ${esc(r.study.label)}</title><style>${STYLE}</style></head>
<body>
<header id="summary"><h1>ASD closure plan</h1>
<p>${esc(r.study.label)} · ${r.study.mrPhases} MR phases · ${r.study.heartRateBpm} bpm<br>
<span class="muted">Study package sha256 ${esc(r.study.checksum)} · generated ${esc(r.generatedAt)} by ${esc(r.app)}</span></p>
<p><b>${L ? `Largest defect ${f1(L.maxDiameterMm)} × ${f1(L.minDiameterMm)} mm at phase ${L.phase + 1} (${(r.study.phaseTimes[L.phase] ?? 0).toFixed(2)} R-R)` : 'No defect measured'}</b>${plan.smallest ? `; smallest ${f1(plan.smallest.maxDiameterMm)} mm at phase ${plan.smallest.phase + 1}` : ''}.
Device: ${esc(device.model)}${fit.suggestion ? ` · suggested ${esc(fit.suggestion.model ?? '')} (largest + 2 mm; usual waist ${f1(fit.rangeMm?.[0])}–${f1(fit.rangeMm?.[1])} mm)` : ''}.</p></header>
<section id="participants"><h2>Participants</h2><table><tr><th class="l">Name</th><th class="l">Role</th><th class="l">Identity key</th></tr>${participants}</table></section>
<section id="device"><h2>Device and pose</h2>
<p>${esc(device.model)}: waist ${f1(device.waistMm)} mm, left-atrial disc ${f1(device.laDiscMm)} mm, right-atrial disc ${f1(device.raDiscMm)} mm; cable ${device.cableAttached ? 'attached' : 'detached'}; ${device.visible ? 'shown' : 'hidden'}.<br>
${device.frame === 'septum' ? 'Follows the septum at the defect through the cycle' : 'Pinned in space'}; at end-diastole its waist centre is at ${vec(device.positionMm)} mm (LPS), axis ${vec(device.axis, 3)}, ${f1(Math.hypot(device.offsetMm[0]!, device.offsetMm[1]!))} mm from the defect's centre in the septal plane.</p></section>
<section id="warnings"><h2>Fit warnings</h2>${warnings}</section>
<section id="cycle"><h2>The defect through the cycle</h2><div class="figs">${cyclePlotSvg(plan, fit, null)}</div>
<table><tr><th>Phase</th><th>R-R</th><th>Max mm</th><th>Min mm</th><th>Area mm²</th>${rimHead}<th>Septum mm</th></tr>${rows}</table>
<p class="muted">Rims in mm (deficient under ${DEFICIENT_RIM_MM} mm). Each rim runs in the septal plane from the defect's edge to where the septum ends:</p><ul class="muted">${sources}</ul></section>
<section id="rims"><h2>Rim diagram (en face, from the right atrium)</h2><div class="figs">${deviceSvg(r.endDiastole)}${L && L.phase !== r.endDiastole ? deviceSvg(L.phase) : ''}</div></section>
<section id="views"><h2>Device views</h2>${views}</section>
<section id="comments"><h2>Comments</h2>${comments}</section>
<footer><p class="muted">Measured from the study's masks and MR by Atrium's planner: the septal plane where the atrial masks meet, the defect as the blood-bright part of the septum, its diameters as caliper widths of its outline, rims along each landmark's direction. A planning aid, not a diagnosis: the operator confirms every measure on the images.</p></footer>
</body></html>
`;
}
