import { describe, expect, it } from 'vitest';
import { execFile } from 'node:child_process';
import { mkdtemp, readFile, rm, writeFile } from 'node:fs/promises';
import { tmpdir } from 'node:os';
import { join } from 'node:path';
import { promisify } from 'node:util';
import { createPhantom, centeredGrid } from '../../app/shared/phantom/phantom.ts';
import { openStudy, verifyStudy } from '../../app/shared/study/reader.ts';
import { writeStudy } from '../../app/shared/study/writer.ts';
import { gzip } from '../../app/shared/study/codec.ts';
import { sha256Hex } from '../../app/shared/study/sha256.ts';
import {
  MAX_DIM,
  parseManifest,
  StudyError,
  type Manifest,
} from '../../app/shared/study/schema.ts';
import { writePhantom } from '../../preprocess/writePhantom.ts';
import { memoryStore } from '../support/memoryStudy.ts';
import { memoryPhantom, usGridAt } from '../support/smallPhantom.ts';

/** A small phantom (coarse grids, few phases) so each case runs in milliseconds. */
const smallOptions = (seed = 1) => ({
  seed,
  mrPhases: 3,
  usPhases: 2,
  mrGrid: centeredGrid([24, 20, 16], [7, 7, 8], [5, 8, 10]),
  usGrid: usGridAt([12, 14, 10], [12, 12, 10], [-70, 80, -30]),
});
const smallPhantom = () => createPhantom(smallOptions());
const smallPackage = (seed = 1) => memoryPhantom(smallOptions(seed));

const clone = (m: Manifest): Manifest => JSON.parse(JSON.stringify(m));

async function rejects(
  mutate: (m: Manifest & Record<string, unknown>) => void,
  message: RegExp | string,
) {
  const { manifest } = await smallPackage();
  const m = clone(manifest) as Manifest & Record<string, unknown>;
  mutate(m);
  let error: unknown;
  try {
    parseManifest(m);
  } catch (e) {
    error = e;
  }
  expect(error).toBeInstanceOf(StudyError);
  expect((error as StudyError).file).toBe('manifest.json');
  expect((error as StudyError).message).toMatch(message);
}

describe('study package', () => {
  it('round-trips every chunk byte for byte, phase 0 first', async () => {
    const { source, manifest, phantom } = await smallPackage();
    const study = await openStudy(source);
    expect(study.manifest).toEqual(JSON.parse(JSON.stringify(manifest))); // JSON has no −0
    expect(study.order.slice(0, 5).every((c) => c.phase === 0)).toBe(true);
    expect(study.order.map((c) => c.phase)).toEqual(
      [...study.order.map((c) => c.phase)].sort((a, b) => a - b),
    );
    for (const c of manifest.chunks) {
      expect(await study.loadChunk(c.channel, c.phase)).toEqual(
        await phantom.produce(c.channel, c.phase),
      );
    }
    expect(manifest.chunks).toHaveLength(3 * 4 + 2);
    await expect(verifyStudy(source)).resolves.toBeTruthy();
  });

  it('rejects an unknown version', () =>
    rejects((m) => void (m.version = 2 as never), 'unknown version 2'));
  it('rejects a foreign file', () =>
    rejects((m) => void (m.format = 'nifti' as never), 'not an Atrium study'));
  it('rejects a missing chunk', () => rejects((m) => void m.chunks.pop(), /missing chunk rav\/2/));
  it('rejects an extra chunk', () =>
    rejects(
      (m) =>
        void m.chunks.push({ ...m.chunks.at(-1)!, channel: 'us', phase: 9, file: 'chunks/x.gz' }),
      /extra chunk us\/9/,
    ));
  it('rejects a duplicated chunk', () =>
    rejects(
      (m) => void m.chunks.splice(1, 0, { ...m.chunks[1]!, file: 'chunks/dup.gz' }),
      /listed twice/,
    ));
  it('rejects a wrong declared size', () =>
    rejects((m) => void (m.chunks[0]!.rawBytes += 1), /declares \d+ bytes, its grid needs \d+/));
  it('rejects non-finite spacing', () =>
    rejects((m) => void (m.grids.mr!.spacing[1] = NaN), /spacing\[1\] must be a finite number/));
  it('rejects zero spacing', () =>
    rejects((m) => void (m.grids.mr!.spacing[2] = 0), /spacing\[2\] = 0 must be positive/));
  it('rejects spacing that contradicts the matrix', () =>
    rejects((m) => void (m.grids.mr!.spacing[0] = 3), /contradicts voxelToWorld/));
  it('rejects a singular matrix', () =>
    rejects((m) => {
      const v = m.grids.mr!.voxelToWorld;
      v[8] = v[0]!;
      v[9] = v[1]!;
      v[10] = v[2]!;
      v[0] = 7;
      v[1] = 0;
      v[2] = 0; // k column becomes parallel to i
      v.splice(0, 16, 7, 0, 7, 0, 0, 7, 0, 0, 0, 0, 0, 0, 0, 0, 0, 1);
      m.grids.mr!.spacing = [7, 7, 7];
    }, /singular matrix/));
  it('rejects dimensions over the cap', () =>
    rejects(
      (m) => void (m.grids.mr!.dims[0] = MAX_DIM + 1),
      /dims\[0\] = 2049 is outside \[1, 2048\]/,
    ));
  it('rejects unknown fields', () =>
    rejects((m) => void (m.patientName = 'x'), /unknown field "patientName"/));
  describe('the source block (DICOM UIDs, never the patient)', () => {
    const src = () => ({
      role: 'mr' as const,
      studyInstanceUid: '1.2.826.0.1.3680043.9.7777.1',
      seriesInstanceUid: '2.16.124.113543.6006.99.08975550791105350405',
      frameOfReferenceUid: '1.2.3',
      sopInstanceUids: ['1.2.3.4', '1.2.3.5'],
    });
    it('is optional and kept when valid', async () => {
      const { manifest } = await smallPackage();
      expect(parseManifest(clone(manifest)).source).toBeUndefined();
      const m = clone(manifest);
      m.source = { series: [src()] };
      expect(parseManifest(m).source).toEqual({ series: [src()] });
    });
    it('rejects a malformed or over-long UID, a duplicate, an unknown role', async () => {
      const withSeries = (patch: (s: Record<string, unknown>) => void) => (m: Manifest) => {
        const s = src() as unknown as Record<string, unknown>;
        patch(s);
        m.source = { series: [s as never] };
      };
      await rejects(
        withSeries((s) => (s.studyInstanceUid = '1.2.abc')),
        /source\.series\[0\]\.studyInstanceUid = "1\.2\.abc" is not a valid value/,
      );
      await rejects(
        withSeries((s) => (s.seriesInstanceUid = `1.${'2'.repeat(64)}`)),
        /seriesInstanceUid must be a string of at most 64 characters/,
      );
      await rejects(
        withSeries((s) => (s.sopInstanceUids = ['1.2', '1.2'])),
        /lists an instance twice/,
      );
      await rejects(
        withSeries((s) => (s.sopInstanceUids = [])),
        /must not be empty/,
      );
      await rejects(
        withSeries((s) => (s.role = 'ct')),
        /role = "ct" is not a valid value/,
      );
      await rejects(
        withSeries((s) => (s.frameOfReferenceUid = 7)),
        /frameOfReferenceUid must be a string/,
      );
    });
    it('has no place for a patient name, ID, birth date or accession number', async () => {
      for (const field of ['patientName', 'patientId', 'patientBirthDate', 'accessionNumber']) {
        await rejects(
          (m) => void (m.source = { series: [{ ...src(), [field]: 'x' }] }),
          `unknown field "${field}"`,
        );
        await rejects(
          (m) => void (m.source = { series: [src()], [field]: 'x' } as never),
          `unknown field "${field}"`,
        );
      }
    });
  });
  it('rejects phase times that are not increasing', () =>
    rejects((m) => void (m.modalities.mr!.phaseTimes[2] = 0.1), /strictly increasing/));
  it('rejects chunk files outside chunks/', () =>
    rejects((m) => void (m.chunks[0]!.file = '../../etc/passwd'), /is not a valid value/));

  it('rejects a checksum mismatch, naming the chunk file', async () => {
    const { files, source, manifest } = await smallPackage();
    const f = manifest.chunks[0]!.file;
    const bytes = Uint8Array.from(files.get(f)!);
    bytes[20]! ^= 1;
    files.set(f, bytes);
    const study = await openStudy(source);
    await expect(study.loadChunk('mr', 0)).rejects.toThrow(`${f}: checksum mismatch`);
  });

  it('rejects a truncated chunk by its size before hashing', async () => {
    const { files, source, manifest } = await smallPackage();
    const f = manifest.chunks[1]!.file;
    files.set(f, files.get(f)!.subarray(0, 30));
    await expect(
      (await openStudy(source)).loadChunk(manifest.chunks[1]!.channel, 0),
    ).rejects.toThrow(/is 30 bytes, the manifest declares/);
  });

  it('never inflates past the declared size (a zip bomb with a valid checksum)', async () => {
    const { files, source, manifest } = await smallPackage();
    const bomb = await gzip(new Uint8Array(manifest.chunks[0]!.rawBytes * 50));
    const m = clone(manifest);
    Object.assign(m.chunks[0]!, { bytes: bomb.length, sha256: await sha256Hex(bomb) });
    files.set(m.chunks[0]!.file, bomb);
    files.set('manifest.json', new TextEncoder().encode(JSON.stringify(m)));
    await expect((await openStudy(source)).loadChunk('mr', 0)).rejects.toThrow(
      /decompresses to more than the declared/,
    );
  });

  it('rejects data that is not gzip', async () => {
    const { files, source, manifest } = await smallPackage();
    const junk = new TextEncoder().encode('this is not a gzip stream at all');
    const m = clone(manifest);
    Object.assign(m.chunks[0]!, { bytes: junk.length, sha256: await sha256Hex(junk) });
    files.set(m.chunks[0]!.file, junk);
    files.set('manifest.json', new TextEncoder().encode(JSON.stringify(m)));
    await expect((await openStudy(source)).loadChunk('mr', 0)).rejects.toThrow(
      /is not valid gzip data/,
    );
  });

  it('rejects a manifest that is not JSON, and an extra file in the folder', async () => {
    const a = await smallPackage();
    a.files.set('manifest.json', new TextEncoder().encode('{"format": "atrium-st'));
    await expect(openStudy(a.source)).rejects.toThrow(/manifest.json: is not valid JSON/);
    const b = await smallPackage();
    b.files.set('chunks/stray.gz', new Uint8Array(4));
    await expect(verifyStudy(b.source)).rejects.toThrow('chunks/stray.gz: is an extra file');
  });

  it('a failed write leaves nothing behind', async () => {
    const store = memoryStore();
    const p = smallPhantom();
    await expect(
      writeStudy(store.sink, p.description, (ch, ph) =>
        ch === 'us' ? new Uint8Array(3) : p.produce(ch, ph),
      ),
    ).rejects.toThrow(/has 3 bytes/);
    expect(store.files.size).toBe(0);
  });
});

describe('npm run study -- verify', () => {
  const run = promisify(execFile);
  const cli = (dir: string) =>
    run(process.execPath, ['--import', 'tsx', 'preprocess/cli/study.ts', 'verify', dir]);

  it('exits 0 on a valid package and 1 naming the problem otherwise', async () => {
    const root = await mkdtemp(join(tmpdir(), 'atrium-verify-'));
    try {
      const dir = join(root, 'study');
      const p = smallPhantom();
      const { dirSink } = await import('../../preprocess/studyFs.ts');
      await writeStudy(dirSink(dir), p.description, p.produce);
      const ok = await cli(dir);
      expect(ok.stdout).toMatch(/^ok: .*14 chunks verified/);
      const f = join(dir, 'chunks/mr-001.gz');
      const bytes = await readFile(f);
      bytes[bytes.length - 5]! ^= 0x55;
      await writeFile(f, bytes);
      const err = await cli(dir).then(
        () => null,
        (e: { code: number; stderr: string }) => e,
      );
      expect(err?.code).toBe(1);
      expect(err?.stderr).toContain('chunks/mr-001.gz: checksum mismatch');
    } finally {
      await rm(root, { recursive: true, force: true });
    }
  });

  it('the phantom writer puts the truth file beside the package, not in it', async () => {
    const root = await mkdtemp(join(tmpdir(), 'atrium-truth-'));
    try {
      const dir = join(root, 'ph');
      await writePhantom(dir, smallPhantomOptions());
      const truth = JSON.parse(await readFile(`${dir}.truth.json`, 'utf8'));
      expect(truth.landmarks).toHaveLength(5);
      const manifestText = await readFile(join(dir, 'manifest.json'), 'utf8');
      expect(manifestText).not.toContain('usWorld');
      const manifest = JSON.parse(manifestText);
      // The manifest carries only the points the rims are measured towards (as a user places
      // them); the registration's truth landmarks stay in the truth file.
      expect(manifest.landmarks.map((l: { name: string }) => l.name)).toEqual([
        'rim-aorta',
        'rim-svc',
        'rim-ivc',
        'rim-av-valves',
        'rim-posterior',
      ]);
      for (const l of truth.landmarks) expect(manifestText).not.toContain(`"${l.name}"`);
      expect(manifest.registration).toEqual({
        method: 'none',
        usToMr: [[1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1]],
      });
      expect(truth.usToMr.slice(0, 12).filter((_: number, i: number) => i % 4 === 3)).toEqual([
        6, -4.5, 3,
      ]);
      await expect(
        verifyStudy((await import('../../preprocess/studyFs.ts')).dirSource(dir)),
      ).resolves.toBeTruthy();
    } finally {
      await rm(root, { recursive: true, force: true });
    }
  });
});

function smallPhantomOptions() {
  return {
    mrPhases: 2,
    usPhases: 2,
    mrGrid: centeredGrid([16, 12, 10], [10, 10, 10], [5, 8, 10]),
    usGrid: usGridAt([8, 8, 8], [15, 15, 15], [-60, 80, -40]),
  };
}

describe('the package folder reader', () => {
  it('reads regular files inside the folder only: a link out, a FIFO or a link in is refused', async () => {
    const { dirSource, openRegularInside } = await import('../../preprocess/studyFs.ts');
    const { symlink, mkdir } = await import('node:fs/promises');
    const run = promisify(execFile);
    const root = await mkdtemp(join(tmpdir(), 'atrium-links-'));
    try {
      const dir = join(root, 'pkg');
      await mkdir(dir);
      await writeFile(join(dir, 'ok.bin'), 'fine');
      await writeFile(join(root, 'secret.txt'), 'outside the package');
      await symlink(join(root, 'secret.txt'), join(dir, 'out.bin'));
      await symlink(join(dir, 'ok.bin'), join(dir, 'in.bin'));
      await run('mkfifo', [join(dir, 'fifo.bin')]);
      const src = dirSource(dir);
      expect(new TextDecoder().decode(await src.read('ok.bin', 100))).toBe('fine');
      await expect(src.read('out.bin', 100)).rejects.toThrow(/symbolic link/);
      await expect(src.read('in.bin', 100)).rejects.toThrow(/symbolic link/);
      // Refused at once, not hung on: a FIFO blocks an open() for reading until a writer comes.
      await expect(src.read('fifo.bin', 100)).rejects.toThrow(/not a regular file/);
      await expect(openRegularInside(dir, join(root, 'secret.txt'))).rejects.toThrow(/outside/);
      expect((await src.list!()).sort()).toEqual(['ok.bin']);
    } finally {
      await rm(root, { recursive: true, force: true });
    }
  });
});
