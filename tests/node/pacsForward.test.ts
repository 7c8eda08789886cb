/**
 * The static server's /pacs/ forward (scripts/pacsForward.ts, `npm start -- --pacs`): to the
 * one server fixed at start and nowhere else, GET and POST only, the Authorization header
 * through and the cookie not, no WWW-Authenticate back (the browser would ask in a dialog of
 * its own), `HEAD /pacs/` as the page's check (204), nothing for a page that is not the app's
 * (another site's name for loopback, another origin); without `--pacs`, /pacs/ is not there.
 * A real upstream HTTP server on loopback stands for the PACS.
 */
import { createServer, request, type IncomingHttpHeaders, type Server } from 'node:http';
import { afterAll, beforeAll, describe, expect, it } from 'vitest';
import { startStaticServer, type StaticServer } from '../../scripts/staticServer.ts';
import { tempDir } from '../support/importFixtures.ts';

const { dir, remove } = tempDir();
let upstream: Server;
let seen: { method: string; url: string; headers: IncomingHttpHeaders; body: string }[] = [];
let app: StaticServer, bare: StaticServer;
const logged: string[] = [];

beforeAll(async () => {
  upstream = createServer((req, res) => {
    let body = '';
    req.on('data', (b: Buffer) => (body += b.toString()));
    req.on('end', () => {
      seen.push({ method: req.method!, url: req.url!, headers: req.headers, body });
      res.writeHead(req.headers.authorization ? 200 : 401, {
        'content-type': 'application/dicom+json',
        'www-authenticate': 'Basic realm="pacs"',
        'set-cookie': 'session=1',
      });
      res.end('[]');
    });
  });
  await new Promise<void>((ok) => upstream.listen(0, '127.0.0.1', ok));
  const a = upstream.address();
  const port = typeof a === 'object' && a ? a.port : 0;
  app = await startStaticServer({
    webRoot: dir,
    pacs: `http://127.0.0.1:${port}/dicom-web`,
    log: (l) => logged.push(l),
  });
  bare = await startStaticServer({ webRoot: dir });
});
afterAll(async () => {
  await Promise.all([app?.close(), bare?.close()]);
  await new Promise((ok) => upstream?.close(ok));
  remove();
});

describe('the /pacs/ forward', () => {
  it('forwards GET and POST to the fixed server with only the headers it needs', async () => {
    seen = [];
    const r = await fetch(`${app.url}pacs/studies?PatientName=DOE^J*`, {
      headers: {
        authorization: 'Basic dTpw',
        cookie: 'secret=1',
        accept: 'application/dicom+json',
      },
    });
    expect(r.status).toBe(200);
    expect(await r.text()).toBe('[]');
    expect(r.headers.get('www-authenticate')).toBeNull();
    expect(r.headers.get('set-cookie')).toBeNull();
    expect(seen[0]).toMatchObject({ method: 'GET', url: '/dicom-web/studies?PatientName=DOE^J*' });
    expect(seen[0]!.headers.authorization).toBe('Basic dTpw');
    expect(seen[0]!.headers.cookie).toBeUndefined();
    const post = await fetch(`${app.url}pacs/studies`, {
      method: 'POST',
      headers: { authorization: 'Bearer t', 'content-type': 'multipart/related; boundary=x' },
      body: 'part',
    });
    expect(post.status).toBe(200);
    expect(seen[1]).toMatchObject({ method: 'POST', url: '/dicom-web/studies', body: 'part' });
    // A 401 comes back as the server's status, without the header that opens a browser dialog.
    const no = await fetch(`${app.url}pacs/studies`);
    expect(no.status).toBe(401);
    expect(no.headers.get('www-authenticate')).toBeNull();
    // Nothing logged but the method and the status: no path, no header.
    expect(logged).toEqual(['pacs GET 200', 'pacs POST 200', 'pacs GET 401']);
  });

  it('refuses other methods and paths that leave /pacs/; HEAD /pacs/ is the check', async () => {
    seen = [];
    expect((await fetch(`${app.url}pacs/studies`, { method: 'DELETE' })).status).toBe(405);
    expect((await fetch(`${app.url}pacs/studies`, { method: 'PUT', body: 'x' })).status).toBe(405);
    expect((await fetch(`${app.url}pacs/`, { method: 'HEAD' })).status).toBe(204);
    // The URL parser removes "..": what leaves /pacs/ is refused, never forwarded.
    const raw = await new Promise<number>((ok) => {
      const u = new URL(app.url);
      request({ host: u.hostname, port: u.port, path: '/pacs/%2e%2e/%2e%2e/etc' }, (r) =>
        ok(r.statusCode ?? 0),
      ).end();
    });
    expect(raw).toBe(400);
    expect(seen).toEqual([]);
  });

  it("answers this app's page only: not another site's name for loopback, not another origin", async () => {
    seen = [];
    const status = (headers: Record<string, string>, method = 'GET') =>
      new Promise<number>((ok) => {
        const u = new URL(app.url);
        request({ host: u.hostname, port: u.port, path: '/pacs/studies', method, headers }, (r) =>
          ok(r.statusCode ?? 0),
        ).end();
      });
    const own = new URL(app.url).host;
    // DNS rebinding: a page of rebind.example whose name now resolves to 127.0.0.1.
    expect(await status({ host: `rebind.example:${new URL(app.url).port}` })).toBe(403);
    // Another site's page posting across origins (a form, a fetch without CORS).
    expect(await status({ host: own, origin: 'http://attacker.example' }, 'POST')).toBe(403);
    expect(seen).toEqual([]);
    // The app's own page, by each loopback name, with or without its Origin.
    expect(await status({ host: own, authorization: 'Bearer t' })).toBe(200);
    expect(await status({ host: own, origin: `http://${own}`, authorization: 'Bearer t' })).toBe(
      200,
    );
    const port = new URL(app.url).port;
    expect(await status({ host: `localhost:${port}`, authorization: 'Bearer t' })).toBe(200);
    expect(seen).toHaveLength(3);
  });

  it('is not there without --pacs', async () => {
    // The page's check answers, but not 204 (and not an error, which a console would show).
    expect((await fetch(`${bare.url}pacs/`, { method: 'HEAD' })).status).toBe(200);
    expect((await fetch(`${bare.url}pacs/studies`)).status).toBe(404);
  });
});
