/**
 * DICOMweb in, against a real PACS (issue 32): Debian's Orthanc with its DICOMweb plugin
 * (tests/support/orthanc.ts), seeded with a small MR cine written here (with a patient's name
 * and ID, which the package must not carry) and, where present, the Sunnybrook cine. Search
 * (QIDO-RS) by patient name and by modality, the study's series, then retrieve (WADO-RS) and
 * import: the package must be the one the same files give from disk — the same manifest text
 * (geometry, phase times, source UIDs) and the same chunks byte for byte. Failures name the
 * server and the series and leave nothing at --out: a study that is not there, wrong
 * credentials (an Orthanc with a user), no server, and answers Orthanc never gives (a body cut
 * short, a connection dropped, the wrong content type, a 500, no answer, a body that stalls)
 * from a tiny server of the test.
 */
import { existsSync, mkdirSync, readdirSync, readFileSync, rmSync } from 'node:fs';
import { createServer, type Server } from 'node:http';
import { join } from 'node:path';
import { afterAll, beforeAll, beforeEach, describe, expect, it } from 'vitest';
import { openStudy } from '../../app/shared/study/reader.ts';
import { dirSource } from '../../preprocess/studyFs.ts';
import {
  DicomWebError,
  searchSeries,
  searchStudies,
  type DicomWebServer,
} from '../../preprocess/import/dicomweb.ts';
import { readMultipart } from '../../preprocess/import/multipart.ts';
import { importFromDicomWeb } from '../../preprocess/import/nodeDicomweb.ts';
import { runImport } from '../../preprocess/import/nodeImport.ts';
import { CINE_PATIENT, CINE_SERIES, CINE_STUDY, writeTestCine } from '../support/testCine.ts';
import { expectSamePackage, tempDir } from '../support/importFixtures.ts';
import { runCli } from '../support/cli.ts';
import {
  dicomFiles,
  orthancMissing,
  startOrthanc,
  type OrthancProcess,
} from '../support/orthanc.ts';
import { freePort } from '../support/redis.ts';

const SUNNYBROOK = process.env.SUNNYBROOK_DICOM ?? '../shared/data/sunnybrook/SCD0000101/dicom';
const STUDY = CINE_STUDY;
const SERIES = CINE_SERIES;
const FRAME = '1.2.826.0.1.3680043.9.7777.1.0.1';
const PATIENT = CINE_PATIENT;

const missing = orthancMissing();
const { dir, remove } = tempDir();
let pacs: OrthancProcess | null = null;
let cineFolder = '';
const server = (): DicomWebServer => ({ url: pacs!.dicomWeb });

/** A cine series: 3 slices × 5 phases of 16×12 pixels, 7 mm apart, oblique, with patient tags. */
const writeCine = (folder: string) =>
  writeTestCine(folder, {
    slices: 3,
    phases: 5,
    rows: 12,
    columns: 16,
    pixelSpacing: [1.25, 1.5],
    position: (z) => [10 - 7 * z * Math.sin(0.3), -20, 5 + 7 * z * Math.cos(0.3)],
    orientation: [Math.cos(0.3), 0, Math.sin(0.3), 0, 1, 0],
    frameOfReferenceUid: FRAME,
  });

/** Where the imports keep a broken retrieve's instances (nodeInstanceStore.ts): this file's own. */
const keepIn = () => join(dir, 'kept');
const kept = () => (existsSync(keepIn()) ? readdirSync(keepIn()) : []);

beforeAll(async () => {
  if (missing) return;
  pacs = await startOrthanc();
  cineFolder = join(dir, 'cine');
  writeCine(cineFolder);
  expect(await pacs.seed(dicomFiles(cineFolder))).toBe(15);
  if (existsSync(SUNNYBROOK)) expect(await pacs.seed(dicomFiles(SUNNYBROOK))).toBe(240);
}, 120_000);
afterAll(async () => {
  await pacs?.stop();
  remove();
});
beforeEach((ctx) => ctx.skip(!!missing, missing ?? ''));

describe('DICOMweb from a real Orthanc', () => {
  it('search finds the study by patient name and by modality, and lists its series', async () => {
    // A wildcard, and the whole name (its "^" sent as it is: see dicomweb.ts queryValue).
    const byName = await searchStudies(server(), { patientName: 'DOE*' });
    expect(byName.map((h) => h.studyInstanceUid)).toEqual([STUDY]);
    expect(byName[0]).toMatchObject({ patientName: PATIENT.name, patientId: PATIENT.id });
    expect(byName[0]!.modalities).toEqual(['MR']);
    expect((await searchStudies(server(), { patientName: PATIENT.name })).length).toBe(1);
    const byId = await searchStudies(server(), { patientId: PATIENT.id });
    expect(byId.map((h) => h.studyInstanceUid)).toEqual([STUDY]);
    const byModality = await searchStudies(server(), { modality: 'MR' });
    expect(byModality.map((h) => h.studyInstanceUid)).toContain(STUDY);
    expect(await searchStudies(server(), { modality: 'US' })).toEqual([]);
    expect(await searchStudies(server(), { patientName: 'NOBODY*' })).toEqual([]);

    const series = await searchSeries(server(), STUDY, { frames: true });
    expect(series).toEqual([
      {
        seriesInstanceUid: SERIES,
        modality: 'MR',
        number: 1,
        description: 'SA cine',
        instances: 15,
        frames: 15,
      },
    ]);
  });

  it('retrieve + import gives the package the same files give from disk, with the source UIDs and no patient', async () => {
    const fromDisk = join(dir, 'disk');
    const fromPacs = join(dir, 'pacs');
    await runImport({ mr: [cineFolder], out: fromDisk, label: 'cine' });
    const steps: { step: string; fraction: number }[] = [];
    const r = await importFromDicomWeb({
      server: server(),
      study: STUDY,
      out: fromPacs,
      label: 'cine',
      keepIn: keepIn(),
      onProgress: (p) => steps.push(p),
    });
    expect(r.mrPhases).toBe(5);
    expect(r.retrieved.map((x) => [x.role, x.series.seriesInstanceUid])).toEqual([['mr', SERIES]]);
    // The bar moves through the retrieve and then the import, never back.
    expect(steps.some((p) => p.step === 'retrieve MR' && p.fraction > 0)).toBe(true);
    expect(steps.at(-1)).toEqual({ step: 'done', fraction: 1 });
    for (let i = 1; i < steps.length; i++)
      expect(steps[i]!.fraction).toBeGreaterThanOrEqual(steps[i - 1]!.fraction);
    expect(kept()).toEqual([]);

    expectSamePackage(fromDisk, fromPacs);
    const study = await openStudy(dirSource(fromPacs));
    expect(study.manifest.source).toEqual({
      series: [
        {
          role: 'mr',
          studyInstanceUid: STUDY,
          seriesInstanceUid: SERIES,
          frameOfReferenceUid: FRAME,
          sopInstanceUids: Array.from(
            { length: 15 },
            (_, i) => `1.2.826.0.1.3680043.9.7777.1.${i + 1}`,
          ).sort(),
        },
      ],
    });
    const text = readFileSync(join(fromPacs, 'manifest.json'), 'utf8');
    for (const phi of [PATIENT.name, 'DOE', PATIENT.id, '4711']) expect(text).not.toContain(phi);
    expect(text).not.toMatch(/patient|accession|birth/i);
  });

  it('Sunnybrook over DICOMweb: the same voxels, geometry and phase times as from its folder', async (ctx) => {
    if (!existsSync(SUNNYBROOK)) ctx.skip(`${SUNNYBROOK} is not there (set SUNNYBROOK_DICOM)`);
    const [hit] = await searchStudies(server(), { patientName: 'SCD0000101' });
    expect(hit).toMatchObject({ modalities: ['MR'], instances: 240 });
    const fromDisk = join(dir, 'sb-disk');
    const fromPacs = join(dir, 'sb-pacs');
    await runImport({ mr: [SUNNYBROOK], out: fromDisk, label: 'sb' });
    const r = await importFromDicomWeb({
      server: server(),
      study: hit!.studyInstanceUid,
      out: fromPacs,
      label: 'sb',
    });
    expect(r.mrPhases).toBe(20);
    expect(r.retrieved[0]!.bytes).toBeGreaterThan(30e6);
    expectSamePackage(fromDisk, fromPacs);
    const { manifest } = await openStudy(dirSource(fromPacs));
    const [src] = manifest.source!.series;
    expect(src).toMatchObject({ role: 'mr', studyInstanceUid: hit!.studyInstanceUid });
    expect(src!.sopInstanceUids).toHaveLength(240);
    // Its anonymizer gave each file a frame of reference of its own: none is kept, and said.
    expect(src!.frameOfReferenceUid).toBeUndefined();
    expect(r.warnings.join(' ')).toMatch(/FrameOfReferenceUID is not kept/);
    const text = readFileSync(join(fromPacs, 'manifest.json'), 'utf8');
    expect(text).not.toContain('SCD0000101');
  }, 600_000);
});

// ---- failures ----

/** A server that answers what Orthanc never does, by study UID. */
let fake: Server | null = null;
let fakeUrl = '';
const FAKE_SERIES = '1.9.1';
async function startFake(part: Buffer) {
  fake = createServer((req, res) => {
    const url = req.url ?? '';
    const study = /\/studies\/([0-9.]+)/.exec(url)?.[1] ?? '';
    if (study === '1.5') return; // takes the request and never answers
    if (url.endsWith('/series?includefield=0008103E&includefield=00201209')) {
      if (study === '1.3') {
        res.writeHead(500, { 'content-type': 'text/plain' });
        return res.end('database is locked');
      }
      res.writeHead(200, { 'content-type': 'application/dicom+json' });
      return res.end(
        JSON.stringify([
          {
            '0020000E': { vr: 'UI', Value: [FAKE_SERIES] },
            '00080060': { vr: 'CS', Value: ['MR'] },
            '00201209': { vr: 'IS', Value: [2] },
          },
        ]),
      );
    }
    const head = `--b0undary\r\nContent-Type: application/dicom\r\n\r\n`;
    if (study === '1.1') {
      // One whole part, then half of the second: the body ends without its closing delimiter.
      res.writeHead(200, {
        'content-type': 'multipart/related; type="application/dicom"; boundary=b0undary',
      });
      res.write(Buffer.concat([Buffer.from(head), part, Buffer.from('\r\n')]));
      return res.end(Buffer.concat([Buffer.from(head), part.subarray(0, part.length >> 1)]));
    }
    if (study === '1.2') {
      res.writeHead(200, { 'content-type': 'text/html' });
      return res.end('<html>login</html>');
    }
    if (study === '1.6') {
      // Answers, sends one part's first bytes, then nothing (a stalled proxy or server).
      res.writeHead(200, {
        'content-type': 'multipart/related; type="application/dicom"; boundary=b0undary',
      });
      return res.write(Buffer.concat([Buffer.from(head), part.subarray(0, 500)]));
    }
    if (study === '1.4') {
      // The connection drops mid-body (a proxy's timeout, a server that died).
      res.writeHead(200, {
        'content-type': 'multipart/related; type="application/dicom"; boundary=b0undary',
      });
      res.write(Buffer.concat([Buffer.from(head), part.subarray(0, 500)]));
      return setTimeout(() => res.socket?.destroy(), 50);
    }
    res.writeHead(404).end();
  });
  await new Promise<void>((ok) => fake!.listen(0, '127.0.0.1', ok));
  const a = fake.address();
  fakeUrl = `http://127.0.0.1:${typeof a === 'object' && a ? a.port : 0}/dicom-web`;
}
afterAll(
  () =>
    new Promise<void>((ok) => {
      fake?.closeAllConnections(); // the requests it never answers
      return fake ? fake.close(() => ok()) : ok();
    }),
);

/** The import CLI, as a user runs it: its exit status and stderr. */
/** The command line, its temporary folder (where a broken retrieve keeps instances) this file's. */
const cli = (args: string[], env: Record<string, string> = {}) => {
  mkdirSync(keepIn(), { recursive: true });
  return runCli('preprocess/cli/import.ts', args, { TMPDIR: keepIn(), ...env });
};

describe('DICOMweb failures: a clear message, nothing at --out', () => {
  /**
   * importFromDicomWeb's refusal: a DicomWebError whose message matches; no package. Nothing
   * kept, unless the message says where the instances that arrived whole are (a retrieve that
   * broke): then that folder holds them, and is removed here.
   */
  async function refuses(s: DicomWebServer, study: string, re: RegExp, series?: string[]) {
    const out = join(dir, `refused-${Math.random().toString(36).slice(2)}`);
    const e = await importFromDicomWeb({
      server: s,
      study,
      out,
      keepIn: keepIn(),
      ...(series ? { series } : {}),
    }).catch((x: unknown) => x);
    expect(e, String(e)).toBeInstanceOf(DicomWebError);
    const message = (e as Error).message;
    expect(message).toMatch(re);
    expect(existsSync(out)).toBe(false);
    expect(readdirSync(dir).filter((f) => f.startsWith('refused-'))).toEqual([]);
    const held = /the (\d+) instance\(s\) that arrived whole are kept in (\S+) /.exec(message);
    if (held) {
      expect(readdirSync(held[2]!).length).toBe(Number(held[1]));
      rmSync(keepIn(), { recursive: true, force: true });
    }
    expect(kept()).toEqual([]);
    return message;
  }

  it('a study or series that is not there, and a server that is not there', async () => {
    const url = pacs!.dicomWeb;
    await refuses(
      server(),
      '1.2.3.4',
      new RegExp(`^${url}: study 1\\.2\\.3\\.4: no such study on the server`),
    );
    await refuses(server(), STUDY, /series 1\.2\.3 is not in this study; its series: .*SA cine/, [
      '1.2.3',
    ]);
    const port = await freePort();
    await refuses(
      { url: `http://127.0.0.1:${port}/dicom-web` },
      STUDY,
      new RegExp(`^http://127\\.0\\.0\\.1:${port}/dicom-web: .*connection refused`),
    );
    // Credentials in a URL are refused before anything is sent, and not repeated.
    const msg = await refuses(
      { url: `http://atrium:s3cret@127.0.0.1:${port}/dicom-web` },
      STUDY,
      /credentials in the URL are refused/,
    );
    expect(msg).not.toContain('s3cret');
  });

  it('wrong credentials: 401 from an Orthanc with a user, the password never shown', async () => {
    const locked = await startOrthanc({ user: { name: 'atrium', password: 'right-secret' } });
    try {
      await locked.seed(dicomFiles(cineFolder));
      const msg = await refuses(
        { url: locked.dicomWeb, credentials: { user: 'atrium', password: 'wrong-secret' } },
        STUDY,
        /refused these credentials \(401 Unauthorized\)/,
      );
      expect(msg).not.toContain('wrong-secret');
      await refuses({ url: locked.dicomWeb }, STUDY, /asks for credentials \(401/);
      // The right ones work (search only: the import is the test above's).
      const ok = {
        url: locked.dicomWeb,
        credentials: { user: 'atrium', password: 'right-secret' },
      };
      expect((await searchSeries(ok, STUDY)).map((s) => s.seriesInstanceUid)).toEqual([SERIES]);
      // The command line: a non-zero exit, the server named, the password not.
      const out = join(dir, 'cli-401');
      const r = await cli(
        ['--dicomweb', locked.dicomWeb, '--study', STUDY, '--user', 'atrium', '--out', out],
        { ATRIUM_DICOMWEB_PASSWORD: 'wrong-secret' },
      );
      expect(r.code).toBe(1);
      expect(r.stderr).toContain(
        `error: ${locked.dicomWeb}: the series of study ${STUDY}: the server refused these credentials`,
      );
      expect(r.stderr).not.toContain('wrong-secret');
      expect(existsSync(out)).toBe(false);
    } finally {
      await locked.stop();
    }
  });

  it('a body cut short, a dropped connection, the wrong content type, a 500, no answer, a stalled body', async () => {
    await startFake(readFileSync(dicomFiles(cineFolder)[0]!));
    const s = { url: fakeUrl };
    await refuses(
      s,
      '1.1',
      new RegExp(`^${fakeUrl}: series ${FAKE_SERIES}: the body ends inside part 2 .*truncated`),
    );
    await refuses(s, '1.4', /series 1\.9\.1: the connection broke after \d+ bytes/);
    await refuses(
      s,
      '1.2',
      /series 1\.9\.1: the server answered "text\/html", not multipart\/related/,
    );
    await refuses(
      s,
      '1.3',
      /the series of study 1\.3: the server failed \(500\): database is locked/,
    );
    // A server that never answers, and one whose body stops: given up on, not waited for.
    const impatient = { url: fakeUrl, timeoutMs: 400 };
    await refuses(impatient, '1.5', /the series of study 1\.5: no answer within 0\.4 s/);
    await refuses(
      impatient,
      '1.6',
      /series 1\.9\.1: no data for 0\.4 s after \d+ bytes, 0 instance\(s\)/,
    );
    const out = join(dir, 'cli-truncated');
    const r = await cli([
      '--dicomweb',
      fakeUrl,
      '--study',
      '1.1',
      '--token',
      'tok-123',
      '--out',
      out,
    ]);
    expect(r.code).toBe(1);
    expect(r.stderr).toMatch(
      /error: .*series 1\.9\.1: the body ends inside part 2.*; the 1 instance\(s\) that arrived whole are kept in .*: run the same command again to retrieve only the rest/,
    );
    expect(r.stderr).not.toContain('tok-123');
    expect(existsSync(out)).toBe(false);
    expect(kept().filter((f) => f.startsWith('atrium-dicomweb-'))).toHaveLength(1);
    rmSync(keepIn(), { recursive: true, force: true });
  });
});

describe('the multipart reader', () => {
  const body = (parts: string[], b = 'xyz', close = true) =>
    `preamble\r\n${parts.map((p) => `--${b}\r\nContent-Type: application/dicom\r\n\r\n${p}\r\n`).join('')}${close ? `--${b}--\r\n` : ''}`;
  /** The parts read from `text` handed over in pieces of `size` bytes. */
  async function parts(text: string, size: number, b = 'xyz') {
    const bytes = new TextEncoder().encode(text);
    const out: string[] = [];
    let cur: number[] = [];
    const chunks = (async function* () {
      for (let i = 0; i < bytes.length; i += size) yield bytes.slice(i, i + size);
    })();
    await readMultipart(chunks, b, {
      begin: () => void (cur = []),
      data: (d) => void cur.push(...d),
      end: () => void out.push(String.fromCharCode(...cur)),
    });
    return out;
  }

  it('reads parts whatever the chunking, boundary-like bytes inside a part included', async () => {
    const ps = ['abc', '', '\r\n--xy', 'tail--xyz not at a line start\r\n-'];
    for (const size of [1, 2, 3, 7, 1000]) expect(await parts(body(ps), size)).toEqual(ps);
  });

  it('refuses a body without its closing delimiter and a part shorter than its Content-Length', async () => {
    await expect(parts(body(['abc'], 'xyz', false), 4)).rejects.toThrow(
      /ends inside part 1 \(after 5 of its bytes\)/,
    );
    await expect(parts('--xyz\r\n\r\nabc\r\n--xyz', 4)).rejects.toThrow(
      /ends after part 1 without its closing delimiter/,
    );
    await expect(parts('--xyz\r\n\r\nabc', 4)).rejects.toThrow(
      /ends inside part 1 \(after 3 of its bytes\)/,
    );
    await expect(parts('nothing here', 4)).rejects.toThrow(/holds no part/);
    await expect(parts('--xyz\r\nContent-Length: 5\r\n\r\nabc\r\n--xyz--', 3)).rejects.toThrow(
      /part 1 holds 3 bytes, its Content-Length says 5/,
    );
  });
});
