/**
 * A vitest reporter beside the default one: at the end of a run it prints every skipped test
 * with its reason (`ctx.skip(reason)`; a skip without one says so) and, where
 * ATRIUM_TEST_REPORT names a file, writes the run's files with their seconds, the test counts
 * and the skipped tests there as JSON (npm run bench:tests reads it; .ci/run prints the skips).
 */
import { writeFileSync } from 'node:fs';
import type { Reporter, TestModule } from 'vitest/node';

export interface RunReport {
  files: { file: string; project: string; seconds: number; tests: number; state: string }[];
  tests: { passed: number; failed: number; skipped: number };
  skipped: { test: string; reason: string }[];
}

export default class RunReporter implements Reporter {
  onTestRunEnd(modules: ReadonlyArray<TestModule>): void {
    const report: RunReport = {
      files: [],
      tests: { passed: 0, failed: 0, skipped: 0 },
      skipped: [],
    };
    for (const m of modules) {
      let n = 0;
      for (const t of m.children.allTests()) {
        n++;
        const r = t.result();
        if (r.state === 'passed') report.tests.passed++;
        else if (r.state === 'failed') report.tests.failed++;
        else if (r.state === 'skipped') {
          report.tests.skipped++;
          report.skipped.push({
            test: `${m.relativeModuleId} > ${t.fullName}`,
            reason: r.note ?? 'no reason given',
          });
        }
      }
      const d = m.diagnostic();
      report.files.push({
        file: m.relativeModuleId,
        project: m.project.name,
        // Set-up, import and collection included: what the file costs the run.
        seconds:
          (d.environmentSetupDuration +
            d.prepareDuration +
            d.collectDuration +
            d.setupDuration +
            d.duration) /
          1000,
        tests: n,
        state: m.state(),
      });
    }
    if (report.skipped.length)
      process.stdout.write(
        `\nSkipped tests (${report.skipped.length}):\n${report.skipped.map((s) => `  skipped: ${s.test} — ${s.reason}`).join('\n')}\n`,
      );
    if (process.env.ATRIUM_TEST_REPORT)
      writeFileSync(process.env.ATRIUM_TEST_REPORT, JSON.stringify(report, null, 1) + '\n');
  }
}
