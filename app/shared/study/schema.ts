/**
 * The study package manifest: one schema, one validator. See docs/study-format.md.
 * Everything here is pure so preprocess (Node), the renderer (browser, worker) and tests share it.
 */
import { HEART_RATE_BPM } from '../schema/fields.ts';
import { MAX_PHASES } from '../schema/limits.ts';
import { columnNorms, det3, invertAffine } from '../math/mat4.ts';

import type {
  ChannelKind,
  ModalityId,
  Grid,
  Scanner,
  Channel,
  Registration,
  Landmark,
  SourceSeries,
  StudySource,
  ChunkEntry,
  Manifest,
} from './manifestTypes.ts';

export type * from './manifestTypes.ts';

export const STUDY_FORMAT = 'atrium-study';
export const STUDY_VERSION = 1;
export const MANIFEST_FILE = 'manifest.json';

/** Caps: WebGL2 3D textures on SwiftShader and most GPUs top out at 2048 per side. */
export const MAX_DIM = 2048;
export const MAX_VOXELS_PER_GRID = 256 * 1024 * 1024;
export const MAX_CHANNELS = 16;
export const MAX_MANIFEST_BYTES = 16 * 1024 * 1024;
export const MAX_ECG_SAMPLES = 100_000;
export const MAX_LANDMARKS = 256;
/** A source series' instances: a DICOM folder's cap (preprocess/import/dicomSeries.ts). */
export const MAX_SOURCE_INSTANCES = 20_000;
export const MAX_SOURCE_SERIES = 8;
/** A DICOM UID (PS3.5 §9.1): digits and dots, at most 64 characters. Leading zeros in a
 * component are outside the standard but common in real archives (Sunnybrook's), so allowed. */
export const DICOM_UID = /^[0-9]+(\.[0-9]+)*$/;
export const MAX_UID_LENGTH = 64;

/** A rejected study: names the file and what is wrong with it. */
export class StudyError extends Error {
  constructor(
    readonly file: string,
    readonly problem: string,
  ) {
    super(`${file}: ${problem}`);
    this.name = 'StudyError';
  }
}

const CHUNK_FILE = /^chunks\/[a-z0-9][a-z0-9_-]{0,63}\.gz$/;
/** A name a package file may have: the manifest, or a chunk (no other path, no traversal). */
export const isPackageFile = (path: string) => path === MANIFEST_FILE || CHUNK_FILE.test(path);
const ID = /^[a-z][a-z0-9_-]{0,31}$/;
const HEX64 = /^[0-9a-f]{64}$/;

type Obj = Record<string, unknown>;

function isObj(v: unknown): v is Obj {
  return typeof v === 'object' && v !== null && !Array.isArray(v);
}

class Checker {
  constructor(private readonly file: string) {}
  fail(problem: string): never {
    throw new StudyError(this.file, problem);
  }
  obj(v: unknown, at: string): Obj {
    if (!isObj(v)) this.fail(`${at} must be an object`);
    return v;
  }
  keys(o: Obj, at: string, allowed: readonly string[]): void {
    for (const k of Object.keys(o))
      if (!allowed.includes(k)) this.fail(`${at} has unknown field "${k}"`);
  }
  num(v: unknown, at: string, min = -Infinity, max = Infinity): number {
    if (typeof v !== 'number' || !Number.isFinite(v)) this.fail(`${at} must be a finite number`);
    if (v < min || v > max) this.fail(`${at} = ${v} is outside [${min}, ${max}]`);
    return v;
  }
  int(v: unknown, at: string, min: number, max: number): number {
    const n = this.num(v, at, min, max);
    if (!Number.isInteger(n)) this.fail(`${at} must be an integer`);
    return n;
  }
  str(v: unknown, at: string, re?: RegExp, maxLen = 256): string {
    if (typeof v !== 'string' || v.length > maxLen)
      this.fail(`${at} must be a string of at most ${maxLen} characters`);
    if (re && !re.test(v)) this.fail(`${at} = "${v}" is not a valid value`);
    return v;
  }
  arr(v: unknown, at: string, maxLen: number, exactLen?: number): unknown[] {
    if (!Array.isArray(v)) this.fail(`${at} must be an array`);
    if (v.length > maxLen)
      this.fail(`${at} has ${v.length} entries, more than the cap of ${maxLen}`);
    if (exactLen !== undefined && v.length !== exactLen)
      this.fail(`${at} must have ${exactLen} entries`);
    return v;
  }
  mat4(v: unknown, at: string): number[] {
    const m = this.arr(v, at, 16, 16).map((x, i) => this.num(x, `${at}[${i}]`));
    if (m[12] !== 0 || m[13] !== 0 || m[14] !== 0 || m[15] !== 1)
      this.fail(`${at} is not affine (last row must be 0 0 0 1)`);
    try {
      invertAffine(m);
    } catch {
      this.fail(`${at} is a singular matrix (determinant ${det3(m)})`);
    }
    return m;
  }
}

function parseGrid(c: Checker, v: unknown, at: string): Grid {
  const o = c.obj(v, at);
  c.keys(o, at, ['dims', 'spacing', 'voxelToWorld']);
  const dims = c
    .arr(o.dims, `${at}.dims`, 3, 3)
    .map((x, i) => c.int(x, `${at}.dims[${i}]`, 1, MAX_DIM)) as Grid['dims'];
  const voxels = dims[0] * dims[1] * dims[2];
  if (voxels > MAX_VOXELS_PER_GRID)
    c.fail(`${at} has ${voxels} voxels, over the cap of ${MAX_VOXELS_PER_GRID}`);
  const spacing = c.arr(o.spacing, `${at}.spacing`, 3, 3).map((x, i) => {
    const s = c.num(x, `${at}.spacing[${i}]`);
    if (!(s > 0)) c.fail(`${at}.spacing[${i}] = ${s} must be positive`);
    return s;
  }) as Grid['spacing'];
  const voxelToWorld = c.mat4(o.voxelToWorld, `${at}.voxelToWorld`);
  const norms = columnNorms(voxelToWorld);
  norms.forEach((n, i) => {
    if (Math.abs(n - spacing[i]!) > 1e-4 * Math.max(1, spacing[i]!)) {
      c.fail(
        `${at}.spacing[${i}] = ${spacing[i]} contradicts voxelToWorld, whose column ${i} has length ${n.toFixed(6)}`,
      );
    }
  });
  return { dims, spacing, voxelToWorld };
}

function parsePhaseTimes(c: Checker, v: unknown, at: string): number[] {
  const t = c.arr(v, at, MAX_PHASES).map((x, i) => c.num(x, `${at}[${i}]`, 0, 1));
  if (t.length === 0) c.fail(`${at} must not be empty`);
  for (let i = 0; i < t.length; i++) {
    if (t[i]! >= 1) c.fail(`${at}[${i}] must be below 1 (fraction of the R-R interval)`);
    if (i > 0 && t[i]! <= t[i - 1]!) c.fail(`${at} must be strictly increasing`);
  }
  return t;
}

/**
 * Validate an untrusted manifest. Throws StudyError naming `file` and the first problem found;
 * returns a manifest whose every size has been checked against the caps.
 */
export function parseManifest(json: unknown, file = MANIFEST_FILE): Manifest {
  const c = new Checker(file);
  const o = c.obj(json, 'manifest');
  if (o.format !== STUDY_FORMAT)
    c.fail(`not an Atrium study (format is ${JSON.stringify(o.format)})`);
  if (o.version !== STUDY_VERSION)
    c.fail(
      `unknown version ${JSON.stringify(o.version)} (this reader knows version ${STUDY_VERSION})`,
    );
  c.keys(o, 'manifest', [
    'format',
    'version',
    'label',
    'heartRateBpm',
    'ecg',
    'grids',
    'modalities',
    'channels',
    'registration',
    'landmarks',
    'source',
    'chunks',
  ]);

  const label = o.label === undefined ? undefined : c.str(o.label, 'label', undefined, 128);
  const heartRateBpm = c.num(
    o.heartRateBpm,
    'heartRateBpm',
    HEART_RATE_BPM.min,
    HEART_RATE_BPM.max,
  );

  let ecg: Manifest['ecg'];
  if (o.ecg !== undefined) {
    const e = c.obj(o.ecg, 'ecg');
    c.keys(e, 'ecg', ['sampleRateHz', 'samplesMv']);
    ecg = {
      sampleRateHz: c.num(e.sampleRateHz, 'ecg.sampleRateHz', 1, 10_000),
      samplesMv: c
        .arr(e.samplesMv, 'ecg.samplesMv', MAX_ECG_SAMPLES)
        .map((x, i) => c.num(x, `ecg.samplesMv[${i}]`, -50, 50)),
    };
  }

  const g = c.obj(o.grids, 'grids');
  const gridNames = Object.keys(g);
  if (gridNames.length === 0 || gridNames.length > 8) c.fail('grids must hold 1 to 8 grids');
  const grids: Record<string, Grid> = {};
  for (const name of gridNames) {
    c.str(name, `grid name`, ID);
    grids[name] = parseGrid(c, g[name], `grids.${name}`);
  }

  const m = c.obj(o.modalities, 'modalities');
  c.keys(m, 'modalities', ['mr', 'us']);
  const modalities: Manifest['modalities'] = {};
  for (const id of ['mr', 'us'] as const) {
    if (m[id] === undefined) continue;
    const mo = c.obj(m[id], `modalities.${id}`);
    c.keys(mo, `modalities.${id}`, ['grid', 'phaseTimes', 'scanner', 'values']);
    const grid = c.str(mo.grid, `modalities.${id}.grid`, ID);
    if (!grids[grid]) c.fail(`modalities.${id}.grid names unknown grid "${grid}"`);
    modalities[id] = {
      grid,
      phaseTimes: parsePhaseTimes(c, mo.phaseTimes, `modalities.${id}.phaseTimes`),
    };
    if (mo.scanner !== undefined) {
      if (id !== 'mr') c.fail(`modalities.${id}.scanner: only the primary grid names its scanner`);
      modalities[id].scanner = c.str(
        mo.scanner,
        `modalities.${id}.scanner`,
        /^(MR|CT)$/,
      ) as Scanner;
    }
    if (mo.values !== undefined) {
      const at = `modalities.${id}.values`;
      const v = c.obj(mo.values, at);
      c.keys(v, at, ['unit', 'offset', 'step']);
      modalities[id].values = {
        unit: c.str(v.unit, `${at}.unit`, /^HU$/) as 'HU',
        offset: c.num(v.offset, `${at}.offset`, -4096, 4096),
        step: c.num(v.step, `${at}.step`, 1e-3, 64),
      };
    }
    if (modalities[id].scanner === 'CT' && !modalities[id].values)
      c.fail(`modalities.${id}: a CT grid must say what its bytes measure (values, in HU)`);
  }
  if (!modalities.mr) c.fail('modalities.mr is required');

  const channels: Channel[] = c.arr(o.channels, 'channels', MAX_CHANNELS).map((v, i) => {
    const at = `channels[${i}]`;
    const ch = c.obj(v, at);
    c.keys(ch, at, ['id', 'kind', 'modality', 'structure']);
    const kind = c.str(ch.kind, `${at}.kind`, /^(intensity|mask)$/) as ChannelKind;
    const modality = c.str(ch.modality, `${at}.modality`, /^(mr|us)$/) as ModalityId;
    if (!modalities[modality]) c.fail(`${at}.modality "${modality}" is not among modalities`);
    const out: Channel = { id: c.str(ch.id, `${at}.id`, ID), kind, modality };
    if (ch.structure !== undefined)
      out.structure = c.str(ch.structure, `${at}.structure`, /^[a-z+-]{1,64}$/);
    return out;
  });
  if (channels.length === 0) c.fail('channels must not be empty');
  const channelIds = new Set<string>();
  for (const ch of channels) {
    if (channelIds.has(ch.id)) c.fail(`channel "${ch.id}" is listed twice`);
    channelIds.add(ch.id);
  }

  let registration: Registration | undefined;
  if (o.registration !== undefined) {
    const r = c.obj(o.registration, 'registration');
    c.keys(r, 'registration', ['method', 'usToMr']);
    const usPhases = modalities.us?.phaseTimes.length ?? 0;
    const mats = c
      .arr(r.usToMr, 'registration.usToMr', MAX_PHASES)
      .map((x, i) => c.mat4(x, `registration.usToMr[${i}]`));
    if (mats.length !== 1 && mats.length !== usPhases)
      c.fail(`registration.usToMr must hold 1 matrix or one per ultrasound phase (${usPhases})`);
    registration = {
      method: c.str(r.method, 'registration.method', /^[a-z0-9-]{1,64}$/),
      usToMr: mats,
    };
  }

  let landmarks: Landmark[] | undefined;
  if (o.landmarks !== undefined) {
    landmarks = c.arr(o.landmarks, 'landmarks', MAX_LANDMARKS).map((v, i) => {
      const l = c.obj(v, `landmarks[${i}]`);
      c.keys(l, `landmarks[${i}]`, ['name', 'world']);
      return {
        name: c.str(l.name, `landmarks[${i}].name`, /^[a-z0-9 _-]{1,64}$/),
        world: c
          .arr(l.world, `landmarks[${i}].world`, 3, 3)
          .map((x, k) => c.num(x, `landmarks[${i}].world[${k}]`)) as Landmark['world'],
      };
    });
  }

  const source = o.source === undefined ? undefined : parseSource(c, o.source, modalities);

  // Chunks: exactly one per (channel, phase), each with the size its grid implies.
  const expected = new Map<string, number>();
  for (const ch of channels) {
    const mod = modalities[ch.modality]!;
    const [x, y, z] = grids[mod.grid]!.dims;
    for (let p = 0; p < mod.phaseTimes.length; p++) expected.set(`${ch.id}/${p}`, x * y * z);
  }
  const seen = new Set<string>();
  const files = new Set<string>();
  let lastPhase = 0;
  const chunks: ChunkEntry[] = c.arr(o.chunks, 'chunks', MAX_CHANNELS * MAX_PHASES).map((v, i) => {
    const at = `chunks[${i}]`;
    const e = c.obj(v, at);
    c.keys(e, at, ['channel', 'phase', 'file', 'encoding', 'bytes', 'rawBytes', 'sha256']);
    const channel = c.str(e.channel, `${at}.channel`, ID);
    const phase = c.int(e.phase, `${at}.phase`, 0, MAX_PHASES - 1);
    const key = `${channel}/${phase}`;
    const want = expected.get(key);
    if (want === undefined) c.fail(`extra chunk ${key}: no such channel and phase`);
    if (seen.has(key)) c.fail(`chunk ${key} is listed twice`);
    seen.add(key);
    if (phase < lastPhase)
      c.fail(`${at} (${key}) is out of order: chunks must be phase-major, phase 0 first`);
    lastPhase = phase;
    const rawBytes = c.int(e.rawBytes, `${at}.rawBytes`, 0, MAX_VOXELS_PER_GRID);
    if (rawBytes !== want)
      c.fail(`chunk ${key} declares ${rawBytes} bytes, its grid needs ${want}`);
    const file = c.str(e.file, `${at}.file`, CHUNK_FILE);
    if (files.has(file)) c.fail(`${at}.file "${file}" is used twice`);
    files.add(file);
    if (e.encoding !== 'gzip') c.fail(`${at}.encoding must be "gzip"`);
    return {
      channel,
      phase,
      file,
      encoding: 'gzip',
      bytes: c.int(e.bytes, `${at}.bytes`, 18, MAX_VOXELS_PER_GRID * 2),
      rawBytes,
      sha256: c.str(e.sha256, `${at}.sha256`, HEX64),
    };
  });
  for (const key of expected.keys()) if (!seen.has(key)) c.fail(`missing chunk ${key}`);

  const out: Manifest = {
    format: STUDY_FORMAT,
    version: STUDY_VERSION,
    heartRateBpm,
    grids,
    modalities,
    channels,
    chunks,
  };
  if (label !== undefined) out.label = label;
  if (ecg) out.ecg = ecg;
  if (registration) out.registration = registration;
  if (landmarks) out.landmarks = landmarks;
  if (source) out.source = source;
  return out;
}

function parseSource(c: Checker, v: unknown, modalities: Manifest['modalities']): StudySource {
  const o = c.obj(v, 'source');
  // Only these keys: a patient's name, ID, birth date or accession number has no place to go.
  c.keys(o, 'source', ['series']);
  const uid = (x: unknown, at: string) => c.str(x, at, DICOM_UID, MAX_UID_LENGTH);
  const series = c.arr(o.series, 'source.series', MAX_SOURCE_SERIES).map((x, i) => {
    const at = `source.series[${i}]`;
    const s = c.obj(x, at);
    c.keys(s, at, [
      'role',
      'studyInstanceUid',
      'seriesInstanceUid',
      'frameOfReferenceUid',
      'sopInstanceUids',
    ]);
    const role = c.str(s.role, `${at}.role`, /^(mr|us)$/) as ModalityId;
    if (!modalities[role]) c.fail(`${at}.role "${role}" is not among modalities`);
    const sops = c
      .arr(s.sopInstanceUids, `${at}.sopInstanceUids`, MAX_SOURCE_INSTANCES)
      .map((u, k) => uid(u, `${at}.sopInstanceUids[${k}]`));
    if (!sops.length) c.fail(`${at}.sopInstanceUids must not be empty`);
    if (new Set(sops).size !== sops.length) c.fail(`${at}.sopInstanceUids lists an instance twice`);
    const out: SourceSeries = {
      role,
      studyInstanceUid: uid(s.studyInstanceUid, `${at}.studyInstanceUid`),
      seriesInstanceUid: uid(s.seriesInstanceUid, `${at}.seriesInstanceUid`),
      sopInstanceUids: sops,
    };
    if (s.frameOfReferenceUid !== undefined)
      out.frameOfReferenceUid = uid(s.frameOfReferenceUid, `${at}.frameOfReferenceUid`);
    return out;
  });
  if (!series.length) c.fail('source.series must not be empty');
  return { series };
}

/** The grid a channel's voxels live on. */
export function gridOf(m: Manifest, channelId: string): Grid {
  const ch = m.channels.find((c) => c.id === channelId);
  if (!ch) throw new Error(`unknown channel ${channelId}`);
  return m.grids[m.modalities[ch.modality]!.grid]!;
}
