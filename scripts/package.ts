/**
 * npm run package -- [--linux|--win|--mac …]: build the renderer and main, stage the demo study,
 * then electron-builder (electron-builder.json). electron-builder rebuilds better-sqlite3 for
 * the Electron version in package.json (npmRebuild, @electron/rebuild: Electron's ABI, not
 * Node's) and unpacks its .node file from the asar. Needs the Electron zip and headers, which
 * are downloaded from GitHub and electronjs.org: machines that reach only package registries
 * cannot package (it says so and exits 1).
 */
import { execFileSync } from 'node:child_process';
import { cpSync, rmSync } from 'node:fs';
import { ensureDemoStudy } from './demoStudy.ts';

const run = (args: string[]) => execFileSync(process.execPath, args, { stdio: 'inherit' });
run(['node_modules/vite/bin/vite.js', 'build', '--logLevel', 'warn']);
run(['--import', 'tsx', 'scripts/buildMain.ts']);
const demo = await ensureDemoStudy((s) => process.stderr.write(`${s}\n`));
rmSync('.cache/package-demo-study', { recursive: true, force: true });
cpSync(demo, '.cache/package-demo-study', { recursive: true });
try {
  run([
    'node_modules/electron-builder/cli.js',
    '--config',
    'electron-builder.json',
    ...process.argv.slice(2),
  ]);
} catch {
  process.stderr.write(
    'electron-builder failed (it downloads the Electron zip and headers for the target; see above)\n',
  );
  process.exit(1);
}
