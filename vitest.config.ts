import { defineConfig } from 'vitest/config';

/*
 * Three tiers (README "Tests"): `fast` is the pure unit files (no browser, no Redis, no
 * registration, no child processes), `node` the Node tests that start processes, Redis or the
 * registration, `e2e` real Chromium. `npm test` runs all three; `npm run test:fast` the first.
 *
 * One budget knob for the long loops (tests/support/budget.ts): ATRIUM_TEST_BUDGET (1 by
 * default, 10 for test:extensive). Sampled loops draw from ATRIUM_TEST_SEED, chosen here once
 * per run when not given (the workers inherit it) and printed, so a failure can be rerun.
 */
process.env.ATRIUM_TEST_SEED ??= String(Math.floor(Math.random() * 2 ** 31));
process.env.ATRIUM_TEST_BUDGET ??= '1';
if (!process.env.VITEST_WORKER_ID)
  process.stderr.write(
    `test budget ${process.env.ATRIUM_TEST_BUDGET}, seed ${process.env.ATRIUM_TEST_SEED} (ATRIUM_TEST_SEED=${process.env.ATRIUM_TEST_SEED} reruns the same samples)\n`,
  );

export default defineConfig({
  test: {
    // Two cores: the Node tiers' files beside the browser files, two at a time.
    maxWorkers: 2,
    // The default summary, and every skipped test with its reason (tests/support/runReport.ts).
    reporters: ['default', './tests/support/runReport.ts'],
    projects: [
      {
        test: {
          name: 'fast',
          include: ['tests/unit/**/*.test.ts'],
          environment: 'node',
          testTimeout: 60_000,
        },
      },
      {
        test: {
          name: 'node',
          include: ['tests/node/**/*.test.ts'],
          environment: 'node',
          testTimeout: 120_000,
        },
      },
      {
        test: {
          name: 'e2e',
          include: ['tests/e2e/**/*.test.ts'],
          environment: 'node',
          globalSetup: ['tests/e2e/globalSetup.ts'],
          testTimeout: 120_000,
          hookTimeout: 300_000,
          // One Chromium page at a time: SwiftShader uses both cores.
          fileParallelism: false,
        },
      },
    ],
  },
});
