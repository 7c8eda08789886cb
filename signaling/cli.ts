/** npm run signaling -- [--port N] [--host H]  (loopback by default; PORT and HOST env too) */
import { parseFlags } from '../app/shared/cliFlags.ts';
import { startSignalingServer } from './server.ts';

const { flags } = parseFlags(process.argv.slice(2));
const port = Number(flags.get('port') ?? process.env.PORT ?? 4444);
const host = flags.get('host') ?? process.env.HOST ?? '127.0.0.1';
if (!Number.isInteger(port) || port < 0 || port > 65535) {
  process.stderr.write('error: --port must be 0–65535\n');
  process.exit(1);
}
const server = await startSignalingServer({ port, host });
process.stdout.write(`${JSON.stringify({ url: server.url, port: server.port })}\n`);
const stop = () => void server.close().then(() => process.exit(0));
process.on('SIGINT', stop);
process.on('SIGTERM', stop);
