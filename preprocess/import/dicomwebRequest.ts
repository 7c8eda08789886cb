/**
 * DICOMweb's transport (issue 32): the server and its credentials, one request (GET, or a POST
 * for STOW-RS) with its failures put in words a user can act on, and the waits a server is given
 * before it is given up on. The searches and the retrieve are dicomweb.ts's.
 *
 * Credentials (a bearer token or basic user and password) travel in the Authorization header
 * only, never in a URL; every message names the server by `redactUrl` (no user info, no query).
 */
export type Credentials = { token: string } | { user: string; password: string };

export interface DicomWebServer {
  /** The DICOMweb base URL (e.g. http://pacs:8042/dicom-web). */
  url: string;
  credentials?: Credentials;
  /** The fetch to use (tests, a host's own); the platform's by default. */
  fetch?: typeof fetch;
  signal?: AbortSignal;
  /** The longest wait for an answer, or for the next bytes of one (ms; 60 s by default). */
  timeoutMs?: number;
}

const WAIT_MS = 60_000;
export const waitMs = (server: DicomWebServer) => server.timeoutMs ?? WAIT_MS;
export const seconds = (ms: number) => `${+(ms / 1000).toFixed(1)} s`;

/** A DICOMweb failure: the server (without credentials), what was asked and the cause. */
export class DicomWebError extends Error {
  constructor(
    readonly server: string,
    readonly what: string,
    readonly problem: string,
    readonly status?: number,
  ) {
    super(`${server}: ${what}: ${problem}`);
    this.name = 'DicomWebError';
  }
}

/** The URL as messages may show it: no user name or password, no query, no fragment. */
export function redactUrl(url: string): string {
  try {
    const u = new URL(url);
    return `${u.protocol}//${u.host}${u.pathname.replace(/\/+$/, '')}`;
  } catch {
    return '(an invalid URL)';
  }
}

function authHeader(c: Credentials | undefined): Record<string, string> {
  if (!c) return {};
  if ('token' in c) return { authorization: `Bearer ${c.token}` };
  const bytes = new TextEncoder().encode(`${c.user}:${c.password}`);
  return { authorization: `Basic ${btoa(String.fromCharCode(...bytes))}` };
}

/** The base URL checked: http(s), no credentials in it (they belong in the header). */
function base(server: DicomWebServer): string {
  let u: URL;
  try {
    u = new URL(server.url);
  } catch {
    throw new DicomWebError(
      '(an invalid URL)',
      'the server',
      `"${redactUrl(server.url)}" is not a URL`,
    );
  }
  if (u.protocol !== 'http:' && u.protocol !== 'https:')
    throw new DicomWebError(redactUrl(server.url), 'the server', 'only http and https are spoken');
  if (u.username || u.password)
    throw new DicomWebError(
      redactUrl(server.url),
      'the server',
      'credentials in the URL are refused (they would be logged): use --token or --user/--password',
    );
  return u.href.replace(/\/+$/, '');
}

/** Why a request failed, in words a user can act on. */
function httpProblem(status: number, hasCredentials: boolean, body: string): string {
  const detail = body.replace(/\s+/g, ' ').trim().slice(0, 160);
  if (status === 401)
    return hasCredentials
      ? 'the server refused these credentials (401 Unauthorized)'
      : 'the server asks for credentials (401 Unauthorized): give --token, or --user and --password';
  if (status === 403) return 'not allowed for these credentials (403 Forbidden)';
  if (status === 404) return 'not on the server (404 Not Found)';
  if (status >= 500) return `the server failed (${status})${detail ? `: ${detail}` : ''}`;
  return `the server answered ${status}${detail ? `: ${detail}` : ''}`;
}

/** Why fetch itself threw (no HTTP answer): connection refused, name unknown, aborted. */
export function networkProblem(e: unknown): string {
  const err = e as { name?: string; message?: string; cause?: { code?: string; message?: string } };
  if (err.name === 'AbortError') return 'cancelled';
  const code = err.cause?.code;
  if (code === 'ECONNREFUSED')
    return 'connection refused (is the server running, and on this port?)';
  if (code === 'ENOTFOUND') return 'the host name is unknown';
  if (code === 'ETIMEDOUT' || code === 'UND_ERR_CONNECT_TIMEOUT') return 'the connection timed out';
  if (code === 'ECONNRESET' || code === 'UND_ERR_SOCKET') return 'the connection was reset';
  return `no answer (${err.cause?.message ?? err.message ?? String(e)})`;
}

/** One request (GET, or a POST with `body`: STOW-RS, export/dicomwebOut.ts); refused by name. */
export async function request(
  server: DicomWebServer,
  path: string,
  accept: string,
  what: string,
  post?: { body: Uint8Array<ArrayBuffer>; contentType: string },
): Promise<Response> {
  const url = `${base(server)}${path}`;
  const name = redactUrl(server.url);
  let r: Response;
  // A server that takes the connection and never answers is given up on (the body's own
  // stalls are timed by its reader: retrieveSeries).
  const late = new AbortController();
  const timer = setTimeout(() => late.abort(), waitMs(server));
  try {
    r = await (server.fetch ?? fetch)(url, {
      headers: {
        accept,
        ...(post ? { 'content-type': post.contentType } : {}),
        ...authHeader(server.credentials),
      },
      ...(post ? { method: 'POST', body: post.body } : {}),
      signal: server.signal ? AbortSignal.any([server.signal, late.signal]) : late.signal,
    });
  } catch (e) {
    const problem = late.signal.aborted
      ? `no answer within ${seconds(waitMs(server))}`
      : networkProblem(e);
    throw new DicomWebError(name, what, problem);
  } finally {
    clearTimeout(timer);
  }
  if (!r.ok) {
    const body = await r.text().catch(() => '');
    throw new DicomWebError(
      name,
      what,
      httpProblem(r.status, !!server.credentials, body),
      r.status,
    );
  }
  return r;
}
