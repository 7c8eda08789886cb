/**
 * A small static server for the browser build: the app at /, a study package at /study/.
 * Loopback by default; paths are resolved inside their roots (no traversal); GET/HEAD only —
 * but for /pacs/, the optional same-origin forward to one DICOMweb server (pacsForward.ts).
 */
import { createReadStream } from 'node:fs';
import { stat } from 'node:fs/promises';
import { createServer, type Server } from 'node:http';
import { pipeline } from 'node:stream';
import { extname, resolve, sep } from 'node:path';
import { PACS_PREFIX, pacsForward } from './pacsForward.ts';

const TYPES: Record<string, string> = {
  '.html': 'text/html; charset=utf-8',
  '.js': 'text/javascript; charset=utf-8',
  '.css': 'text/css; charset=utf-8',
  '.json': 'application/json',
  '.gz': 'application/octet-stream',
  '.png': 'image/png',
  '.svg': 'image/svg+xml',
  '.wasm': 'application/wasm',
};

export interface StaticServer {
  url: string;
  port: number;
  close(): Promise<void>;
}

/**
 * `studyDir` is served at /study/; `studiesRoot`, if given, serves each of its sub-folders at
 * /studies/<name>/ (tests open several studies from one server).
 */
export async function startStaticServer(opts: {
  webRoot: string;
  studyDir?: string;
  studiesRoot?: string;
  host?: string;
  port?: number;
  /** A DICOMweb base URL served at /pacs/ (fixed here, never taken from a request). */
  pacs?: string;
  /** Where the forward says each answer's status (nothing else is logged). */
  log?: (line: string) => void;
}): Promise<StaticServer> {
  const webRoot = resolve(opts.webRoot);
  const studyRoot = opts.studyDir ? resolve(opts.studyDir) : undefined;
  const studiesRoot = opts.studiesRoot ? resolve(opts.studiesRoot) : undefined;
  const forward = opts.pacs ? pacsForward(opts.pacs, opts.log, opts.host) : null;
  const server: Server = createServer(async (req, res) => {
    try {
      if (req.url?.startsWith(PACS_PREFIX)) {
        // The page's check (`HEAD /pacs/`: 204 where there is a forward) answered without an
        // error status where there is none, so a page's console stays clean.
        if (!forward)
          return void res
            .writeHead(req.method === 'HEAD' && req.url === PACS_PREFIX ? 200 : 404)
            .end('no PACS forward configured');
        return forward(req, res);
      }
      if (req.method !== 'GET' && req.method !== 'HEAD') {
        res.writeHead(405).end();
        return;
      }
      const url = new URL(req.url ?? '/', 'http://localhost');
      let path = decodeURIComponent(url.pathname);
      let root = webRoot;
      if (path.startsWith('/study/')) {
        if (!studyRoot) return void res.writeHead(404).end('no study configured');
        root = studyRoot;
        path = path.slice('/study'.length);
      } else if (path.startsWith('/studies/')) {
        if (!studiesRoot) return void res.writeHead(404).end('no studies configured');
        root = studiesRoot;
        path = path.slice('/studies'.length);
      }
      if (path.endsWith('/')) path += 'index.html';
      const file = resolve(root, `.${path}`);
      if (file !== root && !file.startsWith(root + sep)) return void res.writeHead(403).end();
      const info = await stat(file).catch(() => undefined);
      if (!info?.isFile()) return void res.writeHead(404).end('not found');
      res.writeHead(200, {
        'content-type': TYPES[extname(file)] ?? 'application/octet-stream',
        'content-length': info.size,
        'cache-control': 'no-cache',
        'x-content-type-options': 'nosniff',
      });
      if (req.method === 'HEAD') return void res.end();
      // A file removed between its stat and its read (a study being replaced) ends this
      // response, cut short; it never takes the server down with an unhandled stream error.
      pipeline(createReadStream(file), res, (err) => {
        if (err) res.destroy();
      });
    } catch {
      if (!res.headersSent) res.writeHead(400);
      res.end();
    }
  });
  await new Promise<void>((ok, fail) => {
    server.once('error', fail);
    server.listen(opts.port ?? 0, opts.host ?? '127.0.0.1', () => ok());
  });
  const addr = server.address();
  const port = typeof addr === 'object' && addr ? addr.port : 0;
  return {
    url: `http://${opts.host ?? '127.0.0.1'}:${port}/`,
    port,
    close: () => new Promise((ok) => server.close(() => ok())),
  };
}
