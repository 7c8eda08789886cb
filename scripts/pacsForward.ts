/**
 * The static server's same-origin forward to one DICOMweb server (`npm start -- --pacs <URL>`,
 * issue 32). A page may call a DICOMweb server only where the server allows the page's origin
 * (CORS), and Orthanc 1.10 sends no CORS headers; the app's Content-Security-Policy
 * (`connect-src 'self'`) allows its own origin only anyway. So /pacs/<path> is forwarded to
 * <base URL>/<path>:
 * - the target is fixed when the server starts, never taken from a request (no open proxy);
 * - GET and POST only (QIDO, WADO, STOW), streamed both ways;
 * - of the request's headers only Accept, Content-Type, Content-Length and Authorization pass;
 *   of the answer's, the content's own — never WWW-Authenticate, which would have the browser
 *   ask for a password in a dialog of its own instead of the panel saying what the server said;
 * - nothing is logged but the method and the status (no path: it holds UIDs; no header);
 * - only the app's own page is answered: a request must name this server by a loopback name
 *   (or the host it was started on) in its Host header, and an Origin, where a browser sends
 *   one, must be that same host. A page of another site whose name it made resolve to loopback
 *   (DNS rebinding) or that posts across origins gets 403, not the patient's images.
 * `HEAD /pacs/` answers 204: how the panel knows the forward is there.
 */
import { request as httpRequest, type IncomingMessage, type ServerResponse } from 'node:http';
import { request as httpsRequest } from 'node:https';

export const PACS_PREFIX = '/pacs/';

const PASSED_IN = ['accept', 'content-type', 'content-length', 'authorization'];
const PASSED_OUT = ['content-type', 'content-length', 'content-location', 'location'];

const LOOPBACK = new Set(['localhost', '127.0.0.1', '[::1]']);

/** Whether the request comes from a page of this server (see above), by Host and Origin. */
export function fromOwnPage(req: IncomingMessage, ownHost?: string): boolean {
  const host = (req.headers.host ?? '').toLowerCase();
  const name = host.replace(/:\d+$/, '');
  if (!LOOPBACK.has(name) && name !== ownHost?.toLowerCase()) return false;
  const origin = req.headers.origin;
  return origin === undefined || origin === `http://${host}` || origin === `https://${host}`;
}

/**
 * The forward's request handler for `base` (http or https, no credentials in it); `ownHost` is
 * the host name the static server listens on, where it is not a loopback one.
 */
export function pacsForward(
  base: string,
  log: (line: string) => void = () => {},
  ownHost?: string,
): (req: IncomingMessage, res: ServerResponse) => void {
  const target = new URL(base);
  if (target.protocol !== 'http:' && target.protocol !== 'https:')
    throw new Error(`--pacs: ${target.protocol} is not http or https`);
  if (target.username || target.password)
    throw new Error('--pacs: credentials in the URL are refused: the page sends its own');
  const root = target.pathname.replace(/\/+$/, '');
  const send = target.protocol === 'https:' ? httpsRequest : httpRequest;
  return (req, res) => {
    if (!fromOwnPage(req, ownHost)) return void res.writeHead(403).end('not a page of this app');
    if (req.method === 'HEAD' && req.url === PACS_PREFIX) return void res.writeHead(204).end();
    if (req.method !== 'GET' && req.method !== 'POST')
      return void res.writeHead(405, { allow: 'GET, POST' }).end();
    // The path as the URL parser normalises it ("..", "%2e%2e"): it must stay under /pacs/.
    const u = new URL(req.url ?? '/', 'http://local');
    if (!u.pathname.startsWith(PACS_PREFIX)) return void res.writeHead(400).end();
    const headers: Record<string, string> = {};
    for (const h of PASSED_IN) {
      const v = req.headers[h];
      if (typeof v === 'string') headers[h] = v;
    }
    const upstream = send(
      {
        protocol: target.protocol,
        hostname: target.hostname,
        port: target.port,
        method: req.method,
        path: `${root}/${u.pathname.slice(PACS_PREFIX.length)}${u.search}`,
        headers,
      },
      (answer) => {
        const out: Record<string, string> = {};
        for (const h of PASSED_OUT) {
          const v = answer.headers[h];
          if (typeof v === 'string') out[h] = v;
        }
        log(`pacs ${req.method} ${answer.statusCode}`);
        res.writeHead(answer.statusCode ?? 502, { ...out, 'cache-control': 'no-store' });
        answer.pipe(res);
        // The server's body broke off: so does the page's (never an unhandled stream error).
        answer.once('error', () => res.destroy());
        // The page went away (Cancel): stop reading from the server too.
        res.once('close', () => answer.destroy());
      },
    );
    upstream.once('error', () => {
      log(`pacs ${req.method} 502`);
      if (!res.headersSent) res.writeHead(502).end('the PACS forward cannot reach its server');
      else res.destroy();
    });
    req.once('close', () => {
      if (!req.complete) upstream.destroy();
    });
    req.once('error', () => upstream.destroy());
    req.pipe(upstream);
  };
}
