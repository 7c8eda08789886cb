/**
 * npm start: the app with the demo study. Electron where its binary is installed; otherwise
 * says so and serves the browser build on a loopback port, printing the URL.
 *   npm start -- [--study <dir>] [--port N] [--web]
 */
import { execFileSync, spawn } from 'node:child_process';
import { resolve } from 'node:path';
import { ensureDemoStudy } from '../preprocess/demoStudy.ts';
import { parseFlags } from '../preprocess/cli/args.ts';
import { electronBinary } from './electronBinary.ts';
import { startStaticServer } from './staticServer.ts';

const { flags } = parseFlags(process.argv.slice(2));
const log = (s: string) => process.stderr.write(`${s}\n`);
const study = flags.has('study') ? resolve(flags.get('study')!) : await ensureDemoStudy(log);

log('building the renderer…');
execFileSync(process.execPath, ['node_modules/vite/bin/vite.js', 'build', '--logLevel', 'warn'], {
  stdio: 'inherit',
});

const electron = electronBinary();
if ('path' in electron && !flags.has('web')) {
  execFileSync(process.execPath, ['--import', 'tsx', 'scripts/buildMain.ts'], { stdio: 'inherit' });
  const child = spawn(electron.path, ['app/main/dist/main.js', `--study=${study}`], {
    stdio: 'inherit',
  });
  child.on('exit', (code) => process.exit(code ?? 0));
} else {
  if ('missing' in electron)
    log(`Electron is not available: ${electron.missing}.\nServing the browser build instead.`);
  const port = Number(flags.get('port') ?? process.env.PORT ?? 5173);
  const server = await startStaticServer({ webRoot: 'dist/web', studyDir: study, port });
  process.stdout.write(
    `Atrium (browser build) at ${server.url}  — study: ${study}\nPress Ctrl+C to stop.\n`,
  );
  const stop = () => void server.close().then(() => process.exit(0));
  process.on('SIGINT', stop);
  process.on('SIGTERM', stop);
}
