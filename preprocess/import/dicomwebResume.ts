/**
 * A retrieve that resumes (issue 32): a series is fetched into an `InstanceStore` that keeps
 * each whole instance by its SOPInstanceUID. The first try asks for the whole series in one
 * WADO-RS answer; an instance is kept once its part has ended, so a connection that breaks, or
 * a Cancel, leaves the instances that arrived whole. The next try lists the series' instances
 * (QIDO-RS) and asks only for those not held, one WADO-RS instance request each
 * (`/studies/{s}/series/{se}/instances/{i}`). Portable (fetch, Blob): the app's PACS section
 * keeps the instances in memory; the command line on disk (nodeInstanceStore.ts).
 */
import {
  DicomWebError,
  qido,
  seriesPath,
  redactUrl,
  retrieveSeries,
  text,
  type DicomWebServer,
  type InstanceSink,
} from './dicomweb.ts';
import { readDicomHeader, str, tag } from './dicomParse.ts';

/** Where a resumable retrieve keeps whole instances (Part 10 bytes), by SOPInstanceUID. */
export interface InstanceStore {
  has(sop: string): boolean;
  put(sop: string, instance: Blob): void | Promise<void>;
  /** How many instances are held. */
  readonly size: number;
}

/** A store in memory (the browser's): the instances in arrival order. */
export function memoryInstanceStore(): InstanceStore & { instances: Map<string, Blob> } {
  const instances = new Map<string, Blob>();
  return {
    instances,
    has: (sop) => instances.has(sop),
    put: (sop, b) => void instances.set(sop, b),
    get size() {
      return instances.size;
    },
  };
}

export interface ResumeProgress {
  /** Instances held (kept before this try and fetched in it). */
  held: number;
  /** The series' instances, where known. */
  of: number | null;
  /** Bytes received in this try. */
  bytes: number;
}

/** QIDO-RS: a series' SOPInstanceUIDs. */
export async function listInstances(
  server: DicomWebServer,
  study: string,
  series: string,
): Promise<string[]> {
  const rows = await qido(
    server,
    `${seriesPath(study, series)}/instances?includefield=00080018`,
    `the instances of series ${series}`,
  );
  return rows.map((r) => text(r, '00080018')).filter(Boolean);
}

/** A sink that gathers each part into a Blob and hands it on, whole, when the part ends. */
function wholeInstances(
  keep: (b: Blob) => Promise<void>,
  onData: (n: number) => void,
): InstanceSink {
  let parts: Uint8Array<ArrayBuffer>[] = [];
  return {
    begin: () => void (parts = []),
    data: (b) => {
      // Copied: the multipart reader may hand out views of its own buffer.
      parts.push(new Uint8Array(b));
      onData(b.length);
    },
    end: () => keep(new Blob(parts, { type: 'application/dicom' })),
  };
}

/** The SOPInstanceUID an instance names in its own header. */
async function sopOf(server: DicomWebServer, series: string, b: Blob, n: number) {
  const h = await readDicomHeader({ name: `instance ${n}`, blob: b }).catch((e: Error) => {
    throw new DicomWebError(
      redactUrl(server.url),
      `series ${series}`,
      `instance ${n} is not a DICOM file: ${e.message}`,
    );
  });
  const sop = (str(h.dataset, tag(0x0008, 0x0018)) ?? '').replace(/\0/g, '').trim();
  if (!sop)
    throw new DicomWebError(
      redactUrl(server.url),
      `series ${series}`,
      `instance ${n} has no SOPInstanceUID`,
    );
  return sop;
}

/**
 * Fetch what `store` lacks of a series: the whole series when it holds nothing, else only the
 * missing instances. Resolves with how many instances this try fetched and, when it resumed,
 * the series' instances as the server lists them now (a store may hold one the series no
 * longer has); throws DicomWebError
 * (server, series or instance, cause) with what arrived whole kept in `store`.
 */
export async function retrieveMissing(
  server: DicomWebServer,
  study: string,
  series: string,
  store: InstanceStore,
  o: { expected?: number | null; onProgress?: (p: ResumeProgress) => void } = {},
): Promise<{ fetched: number; resumed: boolean; instances: string[] | null }> {
  let bytes = 0,
    fetched = 0,
    of = o.expected ?? null;
  const report = () => o.onProgress?.({ held: store.size, of, bytes });
  const keep = (sop: string | null) =>
    wholeInstances(
      async (b) => {
        const uid = sop ?? (await sopOf(server, series, b, store.size + 1));
        if (!store.has(uid)) fetched++;
        await store.put(uid, b);
        report();
      },
      (n) => {
        bytes += n;
        report();
      },
    );
  if (!store.size) {
    await retrieveSeries(server, study, series, keep(null), { expected: of });
    return { fetched, resumed: false, instances: null };
  }
  const all = await listInstances(server, study, series);
  of = all.length;
  report();
  for (const sop of all.filter((s) => !store.has(s)))
    await retrieveSeries(server, study, series, keep(sop), { instance: sop });
  return { fetched, resumed: true, instances: all };
}
