/**
 * Multi-frame DICOM through the importer (issue: real scanners' data): an Enhanced MR cine is
 * placed by its functional groups and imports as the same study as its classic single-frame
 * series; 3D ultrasound DICOM — Enhanced US Volume and Philips QLAB's Cartesian export — is read
 * with its geometry and volume times (from the R wave by the trigger delays, else from the
 * first volume; the phantom's ultrasound as Enhanced US DICOM registers as its MetaImage does),
 * and the vendors' private formats and 2D loops are named and refused before the MR is read.
 * Files written here (tests/support/dicomWriter.ts, dicomMultiFrame.ts; the Enhanced US Volume
 * by the product's writer, preprocess/studyUltrasound.ts), read by the real readers (GDCM
 * through @itk-wasm/dicom for the tags it gives, our data-set reader for the functional groups).
 */
import { existsSync, mkdirSync, readFileSync, writeFileSync } from 'node:fs';
import { join } from 'node:path';
import { beforeAll, describe, expect, it } from 'vitest';
import { importDir } from '../support/importFixtures.ts';
import { writeDicomSlice } from '../support/dicomWriter.ts';
import {
  writeEnhancedMr,
  writeEnhancedUs,
  writePhilipsCartesian,
  writeUltrasoundOther,
  type EnhancedFrame,
} from '../support/dicomMultiFrame.ts';
import { openStudy } from '../../app/shared/study/reader.ts';
import { dirSource } from '../../preprocess/studyFs.ts';
import { readImagePath, runImport } from '../../preprocess/import/nodeImport.ts';
import { nodeBackend, nodeFile } from '../../preprocess/import/nodeIo.ts';
import { readDicomHeader } from '../../preprocess/import/dicomParse.ts';
import { frameInfos, frameReader } from '../../preprocess/import/dicomFrames.ts';
import { ImportError } from '../../preprocess/import/volume.ts';
import { readUltrasoundDicom, usPhaseTimes } from '../../preprocess/import/dicomUltrasound.ts';
import { importInputsOf, tre, type PhantomInputs } from '../../preprocess/import/exportPhantom.ts';

const { dir, phantomInputs } = importDir();
const out = (name: string) => join(dir, `${name}-study`);
const fails = (p: Promise<unknown>) =>
  p.then(
    () => new Error('resolved'),
    (e: Error) => e,
  );

// An oblique, non-square cine: 3 slices × 4 phases of 10 columns × 6 rows.
const SLICES = 3,
  PHASES = 4,
  COLS = 10,
  ROWS = 6,
  BPM = 72;
const ORIENT: [number, number, number, number, number, number] = [0.8, 0.6, 0, -0.36, 0.48, 0.8];
const NORMAL = [0.48, -0.64, 0.6]; // row × column
const pos = (z: number): [number, number, number] => [
  10 + 7 * z * NORMAL[0]!,
  -4 + 7 * z * NORMAL[1]!,
  3 + 7 * z * NORMAL[2]!,
];
const pixel = (z: number, k: number, i: number) => 200 + ((i * 7 + z * 31 + k * 13) % 97) * 3;
const trigger = (k: number) => (k * 60_000) / BPM / PHASES;

function classicSeries(name: string): string {
  const folder = join(dir, name);
  mkdirSync(folder, { recursive: true });
  for (let z = 0; z < SLICES; z++)
    for (let k = 0; k < PHASES; k++)
      writeDicomSlice(join(folder, `IM-${z}-${k}.dcm`), {
        rows: ROWS,
        columns: COLS,
        position: pos(z),
        orientation: ORIENT,
        pixelSpacing: [1.25, 1.5],
        sliceThickness: 7,
        triggerTimeMs: trigger(k),
        heartRateBpm: BPM,
        instance: z * PHASES + k + 1,
        pixels: Uint16Array.from({ length: ROWS * COLS }, (_, i) => pixel(z, k, i)),
      });
  return folder;
}

/** The same cine as one Enhanced MR file, its frames in a scrambled order. */
function enhancedFile(
  path: string,
  o: { rescale?: [number, number]; implicit?: boolean } = {},
): void {
  const order = Array.from({ length: SLICES * PHASES }, (_, n) => (n * 5) % (SLICES * PHASES));
  const frames: EnhancedFrame[] = order.map((n) => {
    const z = Math.floor(n / PHASES),
      k = n % PHASES;
    return { position: pos(z), triggerMs: trigger(k), temporalIndex: k + 1 };
  });
  const per = ROWS * COLS;
  const pixels = new Uint16Array(per * order.length);
  order.forEach((n, f) => {
    const z = Math.floor(n / PHASES),
      k = n % PHASES;
    for (let i = 0; i < per; i++) {
      const v = pixel(z, k, i);
      pixels[f * per + i] = o.rescale ? (v - o.rescale[1]) / o.rescale[0] : v;
    }
  });
  writeEnhancedMr(path, {
    rows: ROWS,
    columns: COLS,
    frames,
    orientation: ORIENT,
    pixelSpacing: [1.25, 1.5],
    sliceThickness: 7,
    heartRateBpm: BPM,
    ...(o.rescale ? { rescale: o.rescale } : {}),
    implicit: !!o.implicit,
    pixels,
  });
}

describe('Enhanced (multi-frame) MR', () => {
  it('imports as the same study as its classic single-frame series: geometry, phase times, voxels', async () => {
    const classic = out('classic');
    await runImport({ mr: [classicSeries('classic')], out: classic });
    const file = join(dir, 'enhanced.dcm');
    enhancedFile(file);
    // One file passed as the MR, and a folder holding it with a stray file.
    await runImport({ mr: [file], out: out('enhanced') });
    mkdirSync(join(dir, 'enh-folder'));
    writeFileSync(join(dir, 'enh-folder', 'enhanced.dcm'), readFileSync(file));
    writeFileSync(join(dir, 'enh-folder', 'notes.txt'), 'from the scanner');
    const r = await runImport({ mr: [join(dir, 'enh-folder')], out: out('enh-folder') });
    expect(r.warnings.join(' ')).toMatch(/1 file\(s\) skipped, not DICOM: notes\.txt/);
    const a = await openStudy(dirSource(classic));
    for (const name of ['enhanced', 'enh-folder']) {
      const b = await openStudy(dirSource(out(name)));
      const [ga, gb] = [a.manifest.grids.mr!, b.manifest.grids.mr!];
      expect(gb.dims).toEqual([COLS, ROWS, SLICES]);
      expect(gb.dims).toEqual(ga.dims);
      gb.voxelToWorld.forEach((x, i) => expect(x).toBeCloseTo(ga.voxelToWorld[i]!, 5));
      expect(gb.spacing[2]).toBeCloseTo(7, 5);
      expect(b.manifest.heartRateBpm).toBe(BPM);
      b.manifest.modalities.mr!.phaseTimes.forEach((t, k) => expect(t).toBeCloseTo(k / PHASES, 6));
      for (let k = 0; k < PHASES; k++)
        expect(
          Buffer.from(await b.loadChunk('mr', k)).equals(Buffer.from(await a.loadChunk('mr', k))),
        ).toBe(true);
    }
  });

  it('applies the per-frame rescale (Pixel Value Transformation) to each frame', async () => {
    const file = join(dir, 'rescaled.dcm');
    enhancedFile(file, { rescale: [3, 200] }); // stored (v − 200) / 3: every value comes back v
    const f = await nodeFile(file);
    const px = frameReader(f, await readDicomHeader(f), nodeBackend);
    const frame0 = await px.read(0); // frame 0 is slice 0, phase 0 in the scrambled order
    expect(Array.from(frame0.subarray(0, 5))).toEqual([0, 1, 2, 3, 4].map((i) => pixel(0, 0, i)));
  });

  it('truncated, contradictory or incomplete multi-frame files are refused by name', async () => {
    const file = join(dir, 'whole.dcm');
    enhancedFile(file);
    const bytes = readFileSync(file);
    const cut = join(dir, 'cut.dcm');
    writeFileSync(cut, bytes.subarray(0, 900));
    expect((await fails(runImport({ mr: [cut], out: out('cut') }))).message).toMatch(
      /cut\.dcm.*(truncated|ends inside)/,
    );
    const noPos = join(dir, 'nopos.dcm');
    writeEnhancedMr(noPos, {
      rows: 2,
      columns: 2,
      frames: [{ position: [0, 0, 0] }, { position: [0, 0, Number.NaN] }],
      pixels: new Uint16Array(8),
    });
    expect((await fails(runImport({ mr: [noPos], out: out('nopos') }))).message).toMatch(
      /nopos\.dcm frame 2.*ImagePositionPatient \(0020,0032\) missing or malformed/,
    );
    expect(existsSync(out('cut')) || existsSync(out('nopos'))).toBe(false);
  });
});

describe('the data-set reader on damaged files', () => {
  it('every truncation and 300 random byte changes give a header or a named refusal, never a crash', async () => {
    const file = join(dir, 'fuzz-src.dcm');
    enhancedFile(file);
    const bytes = readFileSync(file);
    const header = await readDicomHeader(await nodeFile(file));
    const end = header.pixels!.offset; // the header's bytes: where every element is parsed
    const tryParse = async (b: Uint8Array, name: string) => {
      const f = join(dir, name);
      writeFileSync(f, b);
      try {
        const file = await nodeFile(f);
        const h = await readDicomHeader(file);
        if (h.pixels) return 'ok';
        // Cut between two elements: a well-formed data set without pixels, which the frame
        // reader then refuses by name.
        expect(() => frameReader(file, h, nodeBackend)).toThrow(ImportError);
        return 'no pixels';
      } catch (e) {
        expect(e).toBeInstanceOf(ImportError);
        expect((e as ImportError).file).toBe(name);
        return 'refused';
      }
    };
    const outcomes = new Set<string>();
    for (let cut = 0; cut < end; cut += 37)
      outcomes.add(await tryParse(bytes.subarray(0, cut), 'cut.dcm'));
    expect(outcomes.has('ok')).toBe(false);
    expect(outcomes.has('refused')).toBe(true);
    let seed = 7;
    for (let n = 0; n < 300; n++) {
      const b = Uint8Array.from(bytes);
      for (let j = 0; j < 4; j++) {
        seed = (seed * 1103515245 + 12345) >>> 0;
        b[132 + (seed % (end - 132))] = (seed >>> 8) & 0xff;
      }
      outcomes.add(await tryParse(b, 'flipped.dcm'));
    }
    expect(outcomes.has('ok')).toBe(true); // most changes hit values, not structure
  });

  it('reads an implicit-VR-little-endian data set, sequences of undefined length included', async () => {
    // The same Enhanced file written implicit: the meta group stays explicit, VRs dropped, and
    // the functional groups (defined-length shared, undefined-length per frame) still read.
    const f = join(dir, 'implicit.dcm');
    enhancedFile(f, { implicit: true });
    const h = await readDicomHeader(await nodeFile(f));
    expect(h.transferSyntax).toBe('1.2.840.10008.1.2');
    const frames = frameInfos(h, 'implicit.dcm');
    expect(frames).toHaveLength(SLICES * PHASES);
    // Frame 1 is cine image 5 (the scrambled order): slice 1, phase 1.
    frames[1]!.position.forEach((x, i) => expect(x).toBeCloseTo(pos(1)[i]!, 4));
    expect(frames[1]!.orientation).toEqual(ORIENT);
    expect(frames[1]!.triggerMs).toBeCloseTo(trigger(1), 6);
    // And the whole import: the same voxels as the explicit file's.
    await runImport({ mr: [f], out: out('implicit') });
    const explicit = join(dir, 'explicit.dcm');
    enhancedFile(explicit);
    await runImport({ mr: [explicit], out: out('explicit') });
    const a = await openStudy(dirSource(out('explicit')));
    const b = await openStudy(dirSource(out('implicit')));
    expect(Buffer.compare(await a.loadChunk('mr', 2), await b.loadChunk('mr', 2))).toBe(0);
  });
});

describe('3D ultrasound DICOM', () => {
  let inputs: PhantomInputs;
  beforeAll(async () => {
    inputs = await phantomInputs();
  }, 120_000);

  it('Enhanced US Volume: the phantom’s ultrasound as DICOM reads back exactly and registers within 2 mm', async () => {
    const vols = await Promise.all(inputs.us.map(async (p) => (await readImagePath(p))[0]!));
    const v0 = vols[0]!;
    const rr = 60_000 / inputs.heartRateBpm;
    const file = join(dir, 'us-enhanced.dcm');
    const pixels = new Uint8Array(vols.length * v0.data.length);
    vols.forEach((v, j) => pixels.set(Uint8Array.from(v.data), j * v0.data.length));
    const volume = { dims: v0.dims, voxelToWorld: v0.voxelToWorld, pixels };
    writeEnhancedUs(file, { ...volume, timesMs: inputs.usTimes.map((t) => t * rr) });
    const read = await readUltrasoundDicom([await nodeFile(file)], nodeBackend);
    expect(read.fromTrigger).toBe(true);
    expect(read.volumes).toHaveLength(vols.length);
    read.volumes.forEach((v, j) => {
      expect(v.dims).toEqual(v0.dims);
      v.voxelToWorld.forEach((x, i) => expect(x).toBeCloseTo(v0.voxelToWorld[i]!, 4));
      expect(
        Buffer.from(Uint8Array.from(v.data)).equals(Buffer.from(Uint8Array.from(vols[j]!.data))),
      ).toBe(true);
    });
    expect(read.timesMs!.map((t) => t / rr)).toEqual(
      inputs.usTimes.map((t) => expect.closeTo(t, 12)),
    );
    // With the trigger delays the times run from the R wave, even where the first volume is
    // not at it; without them (a system that records none) from the first volume.
    const late = inputs.usTimes.map((t) => t * rr + 40);
    for (const trigger of [true, false]) {
      const f = join(dir, `us-late-${trigger}.dcm`);
      writeEnhancedUs(f, { ...volume, timesMs: late, trigger });
      const r = await readUltrasoundDicom([await nodeFile(f)], nodeBackend);
      expect(r.fromTrigger).toBe(trigger);
      expect(r.timesMs).toEqual(late.map((t) => expect.closeTo(trigger ? t : t - 40, 9)));
    }
    // Through the whole import, no phase times given: they come from the file.
    const { usTimes: _given, ...given } = importInputsOf(inputs);
    const r = await runImport({ ...given, labels: undefined, us: [file], out: out('us-enh') });
    expect(r.usPhases).toBe(vols.length);
    expect(r.warnings.join(' ')).toMatch(
      /ultrasound volume times from the DICOM \(the cardiac trigger delays\)/,
    );
    for (const m of r.usToMr) expect(tre(m, inputs.truth).mean).toBeLessThan(2);
    const m = (await openStudy(dirSource(out('us-enh')))).manifest;
    m.modalities.us!.phaseTimes.forEach((t, j) => expect(t).toBeCloseTo(inputs.usTimes[j]!, 12));
  }, 240_000);

  it('Philips QLAB Cartesian: volumes of (3001,1001) slices, spacing in cm, FrameTime; a loop past one cycle is cut', async () => {
    const [c, r, s, n] = [5, 4, 3, 6];
    const pixels = Uint8Array.from({ length: c * r * s * n }, (_, i) => (i * 11) % 256);
    const file = join(dir, 'qlab.dcm');
    writePhilipsCartesian(file, {
      rows: r,
      columns: c,
      slices: s,
      volumes: n,
      spacingMm: [0.6, 0.7, 0.8],
      frameTimeMs: 250,
      pixels,
    });
    const read = await readUltrasoundDicom([await nodeFile(file)], nodeBackend);
    expect(read.volumes.map((v) => v.dims)).toEqual(Array(n).fill([c, r, s]));
    read.volumes[0]!.spacing.forEach((x, i) => expect(x).toBeCloseTo([0.6, 0.7, 0.8][i]!, 6));
    expect(Array.from(read.volumes[2]!.data.subarray(0, 4))).toEqual(
      Array.from(pixels.subarray(2 * c * r * s, 2 * c * r * s + 4)),
    );
    expect(read.timesMs).toEqual([0, 250, 500, 750, 1000, 1250]);
    // At 60 bpm one R-R is 1000 ms: the last two volumes belong to the next beat.
    const warnings: string[] = [];
    const t = usPhaseTimes(read.timesMs!, 60, warnings);
    expect(t).toEqual({ times: [0, 0.25, 0.5, 0.75], keep: 4 });
    expect(warnings.join(' ')).toMatch(/spans 1\.25 cycles at 60 bpm: its first 4 volumes/);
  });

  it('vendors’ private 3D formats, 2D loops and MR files are named and refused before the MR is read', async () => {
    const cases: [string, Parameters<typeof writeUltrasoundOther>[1], RegExp][] = [
      [
        'ge.dcm',
        {
          sopClass: '1.2.840.10008.5.1.4.1.1.3.1',
          manufacturer: 'GE Vingmed Ultrasound',
          creator: [0x7fe1, 'GEMS_Ultrasound_MovieGroup_001'],
        },
        /GE 3D\/4D ultrasound: its volumes are in GE's private MovieGroup \(7FE1\)/,
      ],
      [
        // Philips's 3D/4D volumes as the scanner stores them: marked FOR PROCESSING.
        'philips.dcm',
        {
          sopClass: '1.2.840.10008.5.1.4.1.1.3.1',
          manufacturer: 'Philips Medical Systems',
          creator: [0x200d, 'Philips US Imaging DD 017'],
          presentationIntent: 'FOR PROCESSING',
          frames: 24,
        },
        /Philips 3D\/4D ultrasound as the scanner stores it: .*private 200D group .*export them from QLAB as Cartesian DICOM/,
      ],
      [
        // A 2-frame 2D loop carries the same private group: it is told it is 2D (issue 34).
        'philips2d.dcm',
        {
          sopClass: '1.2.840.10008.5.1.4.1.1.3.1',
          manufacturer: 'Philips Medical Systems',
          creator: [0x200d, 'Philips US Imaging DD 017'],
          frames: 2,
        },
        /^read ultrasound \(philips2d\.dcm\): Ultrasound Multi-frame Image Storage without volume geometry: a 2D image or cine loop \(Philips Medical Systems; if it is from a 3D\/4D acquisition, its volumes are in Philips's private 200D group .*\), not a 3D volume$/,
      ],
      [
        'loop.dcm',
        { sopClass: '1.2.840.10008.5.1.4.1.1.3.1', manufacturer: 'Siemens' },
        /Ultrasound Multi-frame Image Storage without volume geometry: a 2D image or cine loop \(Siemens; .*\), not a 3D volume/,
      ],
      [
        'mr.dcm',
        { sopClass: '1.2.840.10008.5.1.4.1.1.4', manufacturer: 'x' },
        /not an ultrasound volume \(SOP class 1\.2\.840\.10008\.5\.1\.4\.1\.1\.4, modality US\)/,
      ],
    ];
    for (const [name, o, re] of cases) {
      writeUltrasoundOther(join(dir, name), o);
      const steps: string[] = [];
      const e = await fails(
        runImport({
          mr: inputs.mr,
          us: [join(dir, name)],
          out: out(name),
          onProgress: (p) => steps.push(p.step),
        }),
      );
      expect(e.message).toMatch(new RegExp(`read ultrasound \\(${name.replace('.', '\\.')}\\)`));
      expect(e.message).toMatch(re);
      expect(steps).toEqual([]); // no step began: the MR was not read
      expect(existsSync(out(name))).toBe(false);
    }
  });
});
