/**
 * The plan report: one self-contained HTML page (styles inline, figures as inline SVG, the
 * device views as JPEG data URLs) that a user can attach to the patient's record, and print to
 * PDF. Every value that came from a user or a peer (names, comments, the study's label) is
 * escaped. Its words and figures are reportText.ts's, which the app's own PDF (reportPdf.ts)
 * lays out too. Pure: the page and the CLI build the input, this writes the text.
 */
import {
  commentMeta,
  devicePose,
  footer,
  noWarningsText,
  PHASE_COLUMNS,
  phaseRows,
  provenanceLine,
  REPORT_TITLE,
  reportFigures,
  RIMS_NOTE,
  rimSources,
  studyLine,
  summaryText,
  viewCaption,
  type ReportInput,
} from './reportText.ts';

export type { ReportInput };

const esc = (s: string) =>
  s.replace(
    /[<>&"']/g,
    (c) => ({ '<': '&lt;', '>': '&gt;', '&': '&amp;', '"': '&quot;', "'": '&#39;' })[c]!,
  );
/** A peer's words (a name, a comment) escaped and bidi-isolated: a U+202E in them reorders nothing else. */
const iso = (s: string) => `<bdi>${esc(s)}</bdi>`;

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
  const { fit } = r;
  const head = PHASE_COLUMNS.map((h) => `<th>${esc(h)}</th>`).join('');
  const rows = phaseRows(r)
    .map((p) => {
      const lead = `<td>${esc(p.phase)}</td><td>${p.rr}</td>`;
      if ('reason' in p)
        return `<tr>${lead}<td class="l" colspan="${PHASE_COLUMNS.length - 2}">${esc(p.reason)}</td></tr>`;
      const cells = p.cells.map((c, i) => {
        const deficient = p.deficient[i - 3]; // the rims follow max, min and area
        return `<td${deficient ? ' class="deficient"' : ''}>${c}</td>`;
      });
      return `<tr>${lead}${cells.join('')}</tr>`;
    })
    .join('');
  const figures = reportFigures(r);
  const summary = summaryText(r);
  const [pose, place] = devicePose(r);
  const warnings = fit.warnings.length
    ? `<ul>${fit.warnings.map((w) => `<li class="${w.severity}" data-warning="${w.id}">${esc(w.text)}</li>`).join('')}</ul>`
    : `<p>${esc(noWarningsText(r))}</p>`;
  const views = r.views.length
    ? `<div class="views">${r.views.map((v) => `<figure><img alt="${esc(v.label)}, phase ${v.phase + 1}" src="${esc(v.png)}"><figcaption>${esc(viewCaption(r, v))}</figcaption></figure>`).join('')}</div>`
    : '<p class="muted">No views were rendered.</p>';
  const comments = r.comments.length
    ? r.comments
        .map(
          (c) =>
            `<div class="thread"><p><b>${iso(c.author)}</b> <span class="muted">${esc(commentMeta(c))}</span></p><blockquote dir="auto">${iso(c.text)}</blockquote>${c.replies
              .map(
                (x) =>
                  `<blockquote><b>${iso(x.author)}</b> <span class="muted">${esc(commentMeta(x))}</span><br>${iso(x.text)}</blockquote>`,
              )
              .join('')}</div>`,
        )
        .join('')
    : '<p class="muted">No comments.</p>';
  const participants = r.participants
    .map(
      (p) =>
        `<tr><td class="l">${iso(p.name)}</td><td class="l">${esc(p.role)}</td><td class="l">${p.fingerprint ? esc(p.fingerprint) : '<span class="muted">–</span>'}</td></tr>`,
    )
    .join('');
  return `<!doctype html>
<html lang="en"><head><meta charset="utf-8"><title>${REPORT_TITLE} — ${esc(r.study.label)}</title><style>${STYLE}</style></head>
<body>
<header id="summary"><h1>${REPORT_TITLE}</h1>
<p>${esc(studyLine(r))}<br>
<span class="muted">${esc(provenanceLine(r))}</span></p>
<p><b>${esc(summary.largest)}</b>${esc(summary.rest)}
${esc(summary.device)}</p></header>
<section id="participants"><h2>Participants</h2><table><tr><th class="l">Name</th><th class="l">Role</th><th class="l">Identity key</th></tr>${participants}</table></section>
<section id="device"><h2>Device and pose</h2>
<p>${esc(pose)}<br>
${esc(place)}</p></section>
<section id="warnings"><h2>Fit warnings</h2>${warnings}</section>
<section id="cycle"><h2>The defect through the cycle</h2><div class="figs">${figures.cycle}</div>
<table><tr>${head}</tr>${rows}</table>
<p class="muted">${esc(RIMS_NOTE)}</p><ul class="muted">${rimSources(r)
    .map((l) => `<li>${esc(l)}</li>`)
    .join('')}</ul></section>
<section id="rims"><h2>Rim diagram (en face, from the right atrium)</h2><div class="figs">${figures.rims.map((f) => f.svg).join('')}</div></section>
<section id="views"><h2>Device views</h2>${views}</section>
<section id="comments"><h2>Comments</h2>${comments}</section>
<footer><p class="muted">${esc(footer(r))}</p></footer>
</body></html>
`;
}
