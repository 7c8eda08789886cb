/**
 * npm start: the app with the demo study. Electron where its binary is installed; otherwise
 * says so and serves the browser build on a loopback port, printing the URL.
 * Also starts the signaling server (with the relay) on loopback port 4444 for shared sessions.
 *   npm start -- [--study <dir>] [--port N] [--signal-port N] [--relays wss://a,wss://b] [--web]
 *     [--pacs <DICOMweb base URL>]
 * `--relays`: further relays (other signaling servers' /relay) that invites made here name, so
 * members fail over to them when one dies (issue 15).
 * `--pacs`: the browser build serves /pacs/ by forwarding to that DICOMweb server
 * (scripts/pacsForward.ts), the Open from PACS section's default server (issue 32).
 */
import { execFileSync, spawn } from 'node:child_process';
import { resolve } from 'node:path';
import { ensureDemoStudy } from './demoStudy.ts';
import { parseFlags } from '../preprocess/cli/args.ts';
import { electronBinary } from './electronBinary.ts';
import { startStaticServer } from './staticServer.ts';
import { startSignalingServer } from '../signaling/server.ts';
import { ensureWebBuild } from './webBuild.ts';

const { flags } = parseFlags(process.argv.slice(2));
const log = (s: string) => process.stderr.write(`${s}\n`);
const study = flags.has('study') ? resolve(flags.get('study')!) : await ensureDemoStudy(log);

await ensureWebBuild((s) => process.stderr.write(`${s}\n`));

// The signaling server (and relay) for shared sessions, on loopback; colleagues at other sites
// need one they can all reach (`npm run signaling -- --host 0.0.0.0` behind TLS).
const signalPort = Number(flags.get('signal-port') ?? process.env.SIGNAL_PORT ?? 4444);
const signaling = await startSignalingServer({ port: signalPort, log }).catch((e: Error) => {
  log(`signaling server not started (${e.message}); shared sessions need one`);
  return null;
});
const relays = flags.get('relays') ?? '';
const pageQuery = new URLSearchParams({
  ...(signaling && { signal: signaling.url }),
  ...(relays && { relays }),
}).toString();
const signalQuery = pageQuery ? `?${pageQuery}` : '';

const electron = electronBinary();
if ('path' in electron && !flags.has('web')) {
  if (flags.has('pacs'))
    log('--pacs serves the browser build: add --web (Open from PACS is there)');
  execFileSync(process.execPath, ['--import', 'tsx', 'scripts/buildMain.ts'], { stdio: 'inherit' });
  const args = ['app/main/dist/main.js', `--study=${study}`];
  if (signaling) args.push(`--signal=${signaling.url}`);
  if (relays) args.push(`--relays=${relays}`);
  const child = spawn(electron.path, args, {
    stdio: 'inherit',
  });
  child.on('exit', (code) => process.exit(code ?? 0));
} else {
  if ('missing' in electron)
    log(`Electron is not available: ${electron.missing}.\nServing the browser build instead.`);
  const port = Number(flags.get('port') ?? process.env.PORT ?? 5173);
  const pacs = flags.get('pacs');
  const server = await startStaticServer({
    webRoot: 'dist/web',
    studyDir: study,
    port,
    ...(pacs ? { pacs, log } : {}),
  });
  process.stdout.write(
    `Atrium (browser build) at ${server.url}${signalQuery}  — study: ${study}\n${pacs ? `PACS: /pacs/ forwards to ${pacs}\n` : ''}Press Ctrl+C to stop.\n`,
  );
  const stop = () =>
    void Promise.all([server.close(), signaling?.close()]).then(() => process.exit(0));
  process.on('SIGINT', stop);
  process.on('SIGTERM', stop);
}
