/**
 * npm run signaling -- [--port N] [--host H] [--allow-origin https://a,https://b] [--behind-tls]
 *   [--redis redis://host:port]   (relay rooms shared with every process on that Redis)
 * (loopback by default; PORT and HOST env too). Off loopback the server must sit behind a TLS
 * terminator (clients accept only wss:// there): say so with --behind-tls.
 */
import { parseFlags } from '../app/shared/cliFlags.ts';
import { startSignalingServer } from './server.ts';

const { flags } = parseFlags(process.argv.slice(2));
const port = Number(flags.get('port') ?? process.env.PORT ?? 4444);
const host = flags.get('host') ?? process.env.HOST ?? '127.0.0.1';
const fail = (why: string) => {
  process.stderr.write(`error: ${why}\n`);
  process.exit(1);
};
if (!Number.isInteger(port) || port < 0 || port > 65535) fail('--port must be 0–65535');
const loopback = /^(localhost|127(\.\d{1,3}){3}|::1)$/.test(host);
if (!loopback && !flags.has('behind-tls'))
  fail(
    `--host ${host} is off loopback: put a TLS terminator in front (clients accept only wss:// there) and pass --behind-tls`,
  );
const allowedOrigins = (flags.get('allow-origin') ?? '')
  .split(',')
  .map((s) => s.trim())
  .filter(Boolean);
const redis = flags.get('redis') ?? process.env.REDIS_URL;
if (redis !== undefined && !/^rediss?:\/\//.test(redis))
  fail('--redis must be a redis:// or rediss:// URL');
// Tuning (and tests): how recent a stream entry a snapshot leaves, the keepalive's period.
const num = (k: string) => (flags.has(k) ? Number(flags.get(k)) : undefined);
const trimMarginMs = num('trim-margin-ms');
const keepaliveMs = num('keepalive-ms');
const server = await startSignalingServer({
  port,
  host,
  allowedOrigins,
  ...(redis
    ? { redis, ...(trimMarginMs !== undefined ? { redisBus: { trimMarginMs } } : {}) }
    : {}),
  ...(keepaliveMs !== undefined ? { relay: { keepaliveMs, snapshotEveryMs: keepaliveMs } } : {}),
}).catch((e: Error) => fail(e.message));
process.stdout.write(`${JSON.stringify({ url: server.url, port: server.port })}\n`);
const stop = () => void server.close().then(() => process.exit(0));
process.on('SIGINT', stop);
process.on('SIGTERM', stop);
