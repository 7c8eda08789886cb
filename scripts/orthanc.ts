/**
 * A real PACS for the DICOMweb tests and `npm run pacs:demo`: Debian's Orthanc (`apt-get install orthanc
 * orthanc-dicomweb`, scripts/systemDeps.ts) with its DICOMweb plugin, from a JSON configuration
 * of its own — a temporary storage folder, a free loopback HTTP port, no DICOM port, and either
 * no authentication or one test user. Started is when Orthanc logs "Orthanc has started" (its
 * own signal, never a sleep); seeded through its REST upload (`POST /instances`), which stores
 * the files as they are, byte for byte.
 */
import { spawn, type ChildProcess } from 'node:child_process';
import { existsSync, mkdtempSync, readdirSync, readFileSync, rmSync, writeFileSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join } from 'node:path';
import { freePort } from './freePort.ts';

export const ORTHANC = 'Orthanc';
export const DICOMWEB_PLUGIN = '/usr/share/orthanc/plugins/libOrthancDicomWeb.so';

export interface OrthancProcess {
  /** The server's root, e.g. http://127.0.0.1:8042 (its REST API). */
  url: string;
  /** The DICOMweb base URL (QIDO-RS, WADO-RS, STOW-RS). */
  dicomWeb: string;
  /** Basic credentials where the server was started with a user. */
  user?: { name: string; password: string };
  /** Upload DICOM files through the REST API; resolves with the number stored. */
  seed(files: readonly string[]): Promise<number>;
  /** Stop it and remove its storage. */
  stop(): Promise<void>;
}

/** The files of a folder (a written series), for `seed`. */
export const dicomFiles = (folder: string) => readdirSync(folder).map((f) => join(folder, f));

/** Why Orthanc cannot run here (for `ctx.skip`), or null when it can. */
export function orthancMissing(): string | null {
  const onPath = (process.env.PATH ?? '').split(':').some((d) => d && existsSync(join(d, ORTHANC)));
  if (!onPath) return `${ORTHANC} is not installed (apt-get install orthanc orthanc-dicomweb)`;
  if (!existsSync(DICOMWEB_PLUGIN))
    return `${DICOMWEB_PLUGIN} is not there (apt-get install orthanc-dicomweb)`;
  return null;
}

function launch(config: string): Promise<ChildProcess> {
  // Orthanc logs to stderr; "--verbose" is not needed for the start line.
  const proc = spawn(ORTHANC, [config], { stdio: ['ignore', 'pipe', 'pipe'] });
  return new Promise((ok, fail) => {
    let log = '';
    const onData = (d: Buffer) => {
      log += d.toString();
      if (/Orthanc has started/.test(log)) {
        proc.stderr!.off('data', onData);
        proc.stderr!.resume();
        proc.stdout!.resume();
        proc.off('exit', onExit);
        ok(proc);
      }
    };
    const onExit = (code: number | null) =>
      fail(new Error(`Orthanc exited (${code}) before it started: ${log.slice(-600)}`));
    proc.stderr!.on('data', onData);
    proc.stdout!.on('data', onData);
    proc.once('error', fail);
    proc.once('exit', onExit);
  });
}

/** Start an Orthanc of its own; `user` turns on HTTP basic authentication for that one user. */
export async function startOrthanc(
  o: { user?: { name: string; password: string }; port?: number } = {},
): Promise<OrthancProcess> {
  const dir = mkdtempSync(join(tmpdir(), 'atrium-orthanc-'));
  let proc: ChildProcess | null = null;
  let port = 0;
  // The free port is found by binding and closing; another process may take it in between,
  // and then Orthanc exits at once: try again on another.
  for (let attempt = 0; !proc; attempt++) {
    port = o.port ?? (await freePort());
    const config = join(dir, 'orthanc.json');
    writeFileSync(
      config,
      JSON.stringify({
        Name: 'atrium-test',
        StorageDirectory: join(dir, 'storage'),
        IndexDirectory: join(dir, 'storage'),
        HttpPort: port,
        HttpServerEnabled: true,
        RemoteAccessAllowed: false,
        DicomServerEnabled: false,
        AuthenticationEnabled: !!o.user,
        RegisteredUsers: o.user ? { [o.user.name]: o.user.password } : {},
        Plugins: [DICOMWEB_PLUGIN],
        DicomWeb: { Enable: true, Root: '/dicom-web/', EnableWado: false },
        StorageCompression: false,
        ConcurrentJobs: 2,
        HttpThreadsCount: 8,
      }),
    );
    try {
      proc = await launch(config);
    } catch (e) {
      if (attempt >= 3 || o.port) {
        rmSync(dir, { recursive: true, force: true });
        throw e;
      }
    }
  }
  const url = `http://127.0.0.1:${port}`;
  const auth: Record<string, string> = o.user
    ? {
        authorization: `Basic ${Buffer.from(`${o.user.name}:${o.user.password}`).toString('base64')}`,
      }
    : {};
  const running = proc;
  return {
    url,
    dicomWeb: `${url}/dicom-web`,
    ...(o.user ? { user: o.user } : {}),
    async seed(files) {
      let stored = 0;
      const queue = [...files];
      const worker = async () => {
        for (let f = queue.shift(); f; f = queue.shift()) {
          const r = await fetch(`${url}/instances`, {
            method: 'POST',
            headers: { ...auth, 'content-type': 'application/dicom' },
            body: readFileSync(f),
          });
          if (!r.ok) throw new Error(`Orthanc refused ${f}: ${r.status} ${await r.text()}`);
          stored++;
        }
      };
      await Promise.all(Array.from({ length: 6 }, worker));
      return stored;
    },
    async stop() {
      if (running.exitCode === null) {
        const exited = new Promise((ok) => running.once('exit', ok));
        running.kill('SIGTERM');
        await exited;
      }
      rmSync(dir, { recursive: true, force: true });
    },
  };
}
