/** Build the browser app and make sure the demo phantom exists before any browser test runs. */
import { execFileSync } from 'node:child_process';
import type { TestProject } from 'vitest/node';
import { ensureDemoStudy } from '../../preprocess/demoStudy.ts';

export default async function setup(project: TestProject): Promise<void> {
  execFileSync(process.execPath, ['node_modules/vite/bin/vite.js', 'build', '--logLevel', 'warn'], {
    stdio: 'inherit',
  });
  const dir = await ensureDemoStudy((s) => process.stderr.write(`${s}\n`));
  project.provide('studyDir', dir);
}

declare module 'vitest' {
  export interface ProvidedContext {
    studyDir: string;
  }
}
