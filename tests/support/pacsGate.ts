/**
 * A gate between the app's `--pacs` forward and a real Orthanc, for the browser tests of Open
 * from PACS and Send Plan to PACS…: a plain HTTP pass-through that counts the requests' paths
 * and can misbehave as a link or a PACS does — stop a series' body part-way (a stalled
 * retrieve, until the page goes away), or answer every POST (a STOW) with an error of its own
 * while the searches and retrieves still pass.
 */
import { createServer, request, type Server } from 'node:http';

export interface Gate {
  url: string;
  /** Request paths (after /dicom-web) since the last `clear()`. */
  paths: string[];
  /** Hold a series' body after this many bytes (null: pass everything). */
  holdAfter: number | null;
  /** Answer POSTs with this status and text instead of passing them (null: pass them). */
  refusePost: { status: number; text: string } | null;
  /** Resolves once a held body has stopped. */
  held: Promise<void>;
  clear(): void;
  close(): Promise<void>;
}

/** A gate to `target` (the server's root, e.g. Orthanc's http://127.0.0.1:8042). */
export async function startGate(target: string): Promise<Gate> {
  const t = new URL(target);
  let onHeld = () => {};
  const g: Gate = {
    url: '',
    paths: [],
    holdAfter: null,
    refusePost: null,
    held: Promise.resolve(),
    clear() {
      g.paths = [];
      g.held = new Promise((ok) => (onHeld = ok));
    },
    close: () => new Promise((ok) => server.close(() => ok())),
  };
  const server: Server = createServer((req, res) => {
    const path = (req.url ?? '/').split('?')[0]!;
    g.paths.push(path.replace(/^\/dicom-web/, ''));
    if (req.method === 'POST' && g.refusePost) {
      const { status, text } = g.refusePost;
      req.resume(); // read the body to its end, then answer
      req.once('end', () => res.writeHead(status, { 'content-type': 'text/plain' }).end(text));
      return;
    }
    const up = request(
      { host: t.hostname, port: t.port, path: req.url, method: req.method, headers: req.headers },
      (answer) => {
        res.writeHead(answer.statusCode ?? 502, answer.headers);
        const holding = g.holdAfter !== null && /\/series\/[^/]+$/.test(path);
        let sent = 0;
        answer.on('data', (b: Buffer) => {
          if (!holding) return void res.write(b);
          if (sent >= g.holdAfter!) return;
          const part = b.subarray(0, g.holdAfter! - sent);
          sent += part.length;
          res.write(part);
          if (sent >= g.holdAfter!) {
            answer.pause();
            onHeld();
          }
        });
        answer.on('end', () => !holding && res.end());
        res.once('close', () => answer.destroy());
      },
    );
    up.once('error', () => res.destroy());
    req.pipe(up);
  });
  await new Promise<void>((ok) => server.listen(0, '127.0.0.1', ok));
  const a = server.address();
  g.url = `http://127.0.0.1:${typeof a === 'object' && a ? a.port : 0}`;
  return g;
}
