/**
 * Shared bits of the benchmarks: environment record, tables, a small SVG line plot, and what every
 * bench writes (docs/bench/<name>.json and .md, the README's block).
 */
import { execFileSync } from 'node:child_process';
import { mkdirSync, readFileSync, writeFileSync } from 'node:fs';
import { cpus, totalmem, platform, release } from 'node:os';

export function environment(browserVersion: string, renderer: string) {
  return {
    machine: `${cpus()[0]?.model ?? 'unknown CPU'} × ${cpus().length}, ${(totalmem() / 2 ** 30).toFixed(0)} GiB, ${platform()} ${release()}`,
    browser: `Chromium ${browserVersion} (headless, playwright-core)`,
    renderer,
    node: process.version,
    date: new Date().toISOString(),
  };
}

export function table(headers: string[], rows: (string | number)[][]): string {
  const fmt = (v: string | number) =>
    typeof v === 'number' ? (Number.isInteger(v) ? String(v) : v.toFixed(v < 10 ? 3 : 1)) : v;
  return [
    `| ${headers.join(' | ')} |`,
    `|${headers.map(() => '---').join('|')}|`,
    ...rows.map((r) => `| ${r.map(fmt).join(' | ')} |`),
  ].join('\n');
}

export interface Series {
  name: string;
  points: { x: number; y: number; label?: string }[];
  color: string;
}

/**
 * A (log-x) line plot as standalone SVG (no dependencies). `scatter`: points only, each labelled
 * point's label alternately above and below (settings, not a curve); `xTicks`: the ticks to
 * draw (default: every point's x).
 */
export function linePlot(
  title: string,
  xLabel: string,
  yLabel: string,
  series: Series[],
  opts: { logX?: boolean; scatter?: boolean; xTicks?: number[] } = {},
): string {
  const W = 640,
    H = 400,
    L = 70,
    R = 20,
    T = 40,
    B = 60;
  const all = series.flatMap((s) => s.points);
  const fx = (x: number) => (opts.logX ? Math.log10(x) : x);
  const xs = all.map((p) => fx(p.x)),
    ys = all.map((p) => p.y);
  const x0 = Math.min(...xs),
    x1 = Math.max(...xs),
    y0 = 0,
    y1 = Math.max(...ys) * 1.1 || 1;
  const px = (x: number) => L + ((fx(x) - x0) / (x1 - x0 || 1)) * (W - L - R);
  const py = (y: number) => H - B - ((y - y0) / (y1 - y0)) * (H - T - B);
  const out = [
    `<svg xmlns="http://www.w3.org/2000/svg" width="${W}" height="${H}" font-family="sans-serif" font-size="12">`,
    `<rect width="${W}" height="${H}" fill="white"/>`,
    `<text x="${W / 2}" y="22" text-anchor="middle" font-size="15">${title}</text>`,
  ];
  out.push(
    `<line x1="${L}" y1="${H - B}" x2="${W - R}" y2="${H - B}" stroke="black"/><line x1="${L}" y1="${T}" x2="${L}" y2="${H - B}" stroke="black"/>`,
  );
  for (let i = 0; i <= 5; i++) {
    const y = y0 + ((y1 - y0) * i) / 5;
    out.push(
      `<text x="${L - 6}" y="${py(y) + 4}" text-anchor="end">${y.toFixed(2)}</text><line x1="${L}" y1="${py(y)}" x2="${W - R}" y2="${py(y)}" stroke="#eee"/>`,
    );
  }
  const ticks = (opts.xTicks ?? [...new Set(all.map((p) => p.x))])
    .filter((t) => fx(t) >= x0 - 1e-9 && fx(t) <= x1 + 1e-9)
    .sort((a, b) => a - b);
  for (const t of ticks)
    out.push(
      `<text x="${px(t)}" y="${H - B + 16}" text-anchor="middle">${t.toFixed(t < 10 ? 1 : 0)}</text>`,
    );
  out.push(`<text x="${(L + W - R) / 2}" y="${H - 18}" text-anchor="middle">${xLabel}</text>`);
  out.push(
    `<text transform="translate(18 ${(T + H - B) / 2}) rotate(-90)" text-anchor="middle">${yLabel}</text>`,
  );
  series.forEach((s, k) => {
    const pts = [...s.points].sort((a, b) => a.x - b.x);
    if (!opts.scatter)
      out.push(
        `<polyline fill="none" stroke="${s.color}" stroke-width="2" points="${pts.map((p) => `${px(p.x)},${py(p.y)}`).join(' ')}"/>`,
      );
    pts.forEach((p, i) => {
      out.push(`<circle cx="${px(p.x)}" cy="${py(p.y)}" r="3.5" fill="${s.color}"/>`);
      if (!p.label) return;
      const dy = opts.scatter && i % 2 ? 16 : -6;
      // A label near the right edge ends at its point instead of running off the plot.
      const end = px(p.x) > W - R - 80;
      out.push(
        `<text x="${px(p.x) + (end ? -5 : 5)}" y="${py(p.y) + dy}" fill="${s.color}"${end ? ' text-anchor="end"' : ''}>${p.label}</text>`,
      );
    });
    out.push(
      `<rect x="${W - R - 190}" y="${T + 4 + k * 18}" width="12" height="12" fill="${s.color}"/><text x="${W - R - 172}" y="${T + 14 + k * 18}">${s.name}</text>`,
    );
  });
  out.push('</svg>');
  return out.join('\n');
}

export const median = (a: number[]) => {
  const s = [...a].sort((x, y) => x - y);
  return s.length % 2 ? s[(s.length - 1) / 2]! : (s[s.length / 2 - 1]! + s[s.length / 2]!) / 2;
};

/** docs/bench/<name>.json: the run's numbers, which the prose and the next runs cite. */
export function writeBenchJson(name: string, result: unknown, indent: 1 | 2 = 2): void {
  mkdirSync('docs/bench', { recursive: true });
  writeFileSync(`docs/bench/${name}.json`, `${JSON.stringify(result, null, indent)}\n`);
}

/**
 * The run's report: docs/bench/<name>.md written and printed, and the README's block between
 * `<!-- bench:<name> … -->` and `<!-- /bench:<name> -->` rewritten with `summary`'s lines (numbers
 * this run printed, never typed by hand); then both are formatted the house way (npm test checks
 * the format).
 */
export function publishReport(name: string, md: string, summary: string[]): void {
  const report = `docs/bench/${name}.md`;
  writeFileSync(report, md);
  process.stdout.write(`${md}\n`);
  const block = [
    `<!-- bench:${name} (written by npm run bench:${name}) -->`,
    ...summary,
    `<!-- /bench:${name} -->`,
  ].join('\n');
  const readme = readFileSync('README.md', 'utf8');
  const marked = new RegExp(`<!-- bench:${name}[\\s\\S]*?<!-- /bench:${name} -->`);
  if (marked.test(readme))
    writeFileSync(
      'README.md',
      readme.replace(marked, () => block),
    );
  execFileSync(
    process.execPath,
    [
      'node_modules/prettier/bin/prettier.cjs',
      '--write',
      '--log-level',
      'warn',
      'README.md',
      report,
    ],
    { stdio: 'inherit' },
  );
}

/** The line that says which of a bench's targets this run did not meet (each target once). */
export function targetsLine(targets: readonly { what: string; met: boolean }[]): string {
  const unmet = targets.filter((t) => !t.met).map((t) => t.what);
  return unmet.length
    ? `${unmet.length} of ${targets.length} targets not met on this machine: ${unmet.join('; ')}.`
    : `All ${targets.length} targets met on this machine.`;
}

/** Median and range of one row's rounds. */
export interface Spread {
  median: number;
  min: number;
  max: number;
  n: number;
}
export const spread = (xs: number[]): Spread => ({
  median: median(xs),
  min: Math.min(...xs),
  max: Math.max(...xs),
  n: xs.length,
});
/** "median (min–max)". */
export const showSpread = (s: Spread, digits = 1) =>
  `${s.median.toFixed(digits)} (${s.min.toFixed(digits)}–${s.max.toFixed(digits)})`;

/**
 * Measure every row once per round, the order reversed on every other round, so the drift of a
 * shared machine falls on every row alike; each row's spread over the rounds comes back.
 */
export async function interleaved<R>(
  rows: readonly R[],
  rounds: number,
  measure: (row: R) => Promise<number>,
): Promise<Spread[]> {
  const out = rows.map(() => [] as number[]);
  for (let r = 0; r < rounds; r++) {
    const order = rows.map((_, i) => i);
    if (r % 2) order.reverse();
    for (const i of order) out[i]!.push(await measure(rows[i]!));
  }
  return out.map(spread);
}
