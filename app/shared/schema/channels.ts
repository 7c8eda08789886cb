/**
 * What a channel is, written once. Every other place — the scene document's channel fields, the
 * lookup-table rows, the RGBA8 texel the MR grid packs, the shader's `ROW_*` / `TEXEL_*` / `CH_*`
 * defines, the CPU twin, the occupancy grid, the histograms, the panel's names, the importer's
 * label values and manifest structures — derives from this table (tldraw's record types and
 * three.js's one list of chunks are the model: a new channel is one row here).
 *
 * Pure: no DOM, Node or three.js.
 */
import type { Scanner } from './ctValues.ts';

export interface ChannelDef {
  readonly id: string;
  /** What the panel calls it. */
  readonly name: string;
  /** What it is called where the study's primary grid is a CT's (absent: `name`). */
  readonly ctName?: string;
  /** The grid its voxels live on: the MR grid (packed four to a texel) or the ultrasound's own. */
  readonly grid: 'mr' | 'us';
  /** Component of its grid's texel: MR grid channels pack as one RGBA8 texel (one fetch). */
  readonly texel: 0 | 1 | 2 | 3;
  /** Layer of the lookup-table texture and index in uBlend / uBrightness. */
  readonly lutRow: number;
  /** A manifest channel's kind. */
  readonly kind: 'intensity' | 'mask';
  /** Masks: the ED label value the importer reads and the manifest's structure name. */
  readonly label?: number;
  readonly structure?: string;
}

export const CHANNELS = [
  { id: 'mr', name: 'MR', ctName: 'CT', grid: 'mr', texel: 0, lutRow: 0, kind: 'intensity' },
  { id: 'us', name: 'Ultrasound', grid: 'us', texel: 0, lutRow: 1, kind: 'intensity' },
  {
    id: 'laa',
    name: 'Left atrium + aorta',
    grid: 'mr',
    texel: 1,
    lutRow: 2,
    kind: 'mask',
    label: 1,
    structure: 'left-atrium+aorta',
  },
  {
    id: 'myo',
    name: 'LV myocardium',
    grid: 'mr',
    texel: 2,
    lutRow: 3,
    kind: 'mask',
    label: 2,
    structure: 'lv-myocardium',
  },
  {
    id: 'rav',
    name: 'Right atrium + ventricle',
    grid: 'mr',
    texel: 3,
    lutRow: 4,
    kind: 'mask',
    label: 3,
    structure: 'right-atrium+ventricle',
  },
] as const satisfies readonly ChannelDef[];

/** One row of the table, with its literal id. */
export type Channel = (typeof CHANNELS)[number] & ChannelDef;
export type ChannelId = Channel['id'];

/** Channel ids in table order (the order of uBlend / uBrightness is LUT_ROW's, not this). */
export const CHANNEL_IDS: readonly ChannelId[] = CHANNELS.map((c) => c.id);

const byId = Object.fromEntries(CHANNELS.map((c) => [c.id, c])) as Record<ChannelId, Channel>;

export const isChannelId = (v: unknown): v is ChannelId =>
  typeof v === 'string' && Object.hasOwn(byId, v);

/**
 * What the page, the slice views and the report call a channel on a study of `scanner`: the
 * primary channel of a CT is "CT" (same channel, grid and texel; ctValues.ts), the rest as named.
 */
export function channelName(id: ChannelId, scanner: Scanner = 'MR'): string {
  const c: ChannelDef = byId[id];
  return (scanner === 'CT' && c.ctName) || c.name;
}

/** Row of each channel in the lookup-table texture (and index in uBlend / uBrightness). */
export const LUT_ROW = Object.fromEntries(CHANNELS.map((c) => [c.id, c.lutRow])) as Record<
  ChannelId,
  number
>;
/** Component of each channel in its grid's texel. */
export const TEXEL = Object.fromEntries(CHANNELS.map((c) => [c.id, c.texel])) as Record<
  ChannelId,
  number
>;
/** Number of lookup-table rows (one per channel). */
export const LUT_ROWS = CHANNELS.length;
/** Channel ids by lookup-table row. */
export const CHANNELS_BY_ROW: readonly ChannelId[] = [...CHANNELS]
  .sort((a, b) => a.lutRow - b.lutRow)
  .map((c) => c.id);

/** The channels packed into the MR grid's RGBA8 texel, in component order. */
export const MR_GRID_CHANNELS: readonly ChannelId[] = CHANNELS.filter((c) => c.grid === 'mr')
  .sort((a, b) => a.texel - b.texel)
  .map((c) => c.id);

/**
 * MR-grid channels by texel component, then the ultrasound: the order the shader fuses in and
 * the order of a package's channel list.
 */
export const GRID_ORDER: readonly Channel[] = [...CHANNELS].sort((a, b) =>
  a.grid === b.grid ? a.texel - b.texel : a.grid === 'mr' ? -1 : 1,
);

/** The segmented structures (soft masks on the MR grid), in texel order. */
export const MASK_CHANNELS = CHANNELS.filter((c) => c.kind === 'mask').sort(
  (a, b) => a.texel - b.texel,
) as readonly Extract<(typeof CHANNELS)[number], { kind: 'mask' }>[];

/**
 * How one study packs its MR grid's channels into a texel: one byte per voxel for MR alone (R8),
 * two for MR and one mask (RG8: MR, then that mask), else four at the table's components (RGBA8;
 * a mask the study lacks packs as zero). So a study keeps the bytes it has, and wherever it has
 * two or more masks every component is where the table puts it (the plan and the standard views
 * read masks by `TEXEL`).
 */
export interface MrGridLayout {
  readonly components: 1 | 2 | 4;
  /** Component of each MR-grid channel the study has (a packed-as-zero mask is listed too). */
  readonly texel: Readonly<Partial<Record<ChannelId, number>>>;
}

/** The layout for the MR-grid channels a study has (the MR intensity is always there). */
export function mrGridLayout(present: Iterable<string>): MrGridLayout {
  const has = new Set(present);
  const masks = MR_GRID_CHANNELS.filter((id) => id !== 'mr' && has.has(id));
  if (masks.length === 0) return { components: 1, texel: { mr: 0 } };
  if (masks.length === 1) return { components: 2, texel: { mr: 0, [masks[0]!]: 1 } };
  return FULL_MR_GRID;
}

/** Every MR-grid channel at its table component: RGBA8. */
export const FULL_MR_GRID: MrGridLayout = {
  components: 4,
  texel: Object.fromEntries(
    CHANNELS.filter((c) => c.grid === 'mr').map((c) => [c.id, c.texel]),
  ) as Partial<Record<ChannelId, number>>,
};

/** A layout's texels in the table's RGBA8 layout (the same array when it already is). */
export function asFullMrGrid(texels: Uint8Array, layout: MrGridLayout): Uint8Array {
  if (layout.components === 4) return texels;
  const n = texels.length / layout.components;
  const out = new Uint8Array(n * 4);
  for (const [id, c] of Object.entries(layout.texel) as [ChannelId, number][]) {
    const to = TEXEL[id];
    for (let i = 0; i < n; i++) out[4 * i + to] = texels[i * layout.components + c]!;
  }
  return out;
}

/** The shader's name for a channel: `CH_<ID>`, `ROW_<ID>`, `TEXEL_<ID>`. */
export const channelMacro = (prefix: 'CH' | 'ROW' | 'TEXEL', id: ChannelId) =>
  `${prefix}_${id.toUpperCase()}`;

/**
 * The channel layout as #defines: every `ROW_*` and `TEXEL_*` and `NUM_LUT_ROWS`, so no shader
 * hard-codes a row or a texel component. TEXEL_* follow the study's MR-grid layout (a channel the
 * layout lacks gets 0 and is never switched on).
 */
export function channelLayoutDefines(layout: MrGridLayout = FULL_MR_GRID): Record<string, string> {
  const d: Record<string, string> = { NUM_LUT_ROWS: String(LUT_ROWS) };
  for (const c of CHANNELS) {
    d[channelMacro('ROW', c.id)] = String(c.lutRow);
    d[channelMacro('TEXEL', c.id)] = String(c.grid === 'mr' ? (layout.texel[c.id] ?? 0) : c.texel);
  }
  return d;
}

// Checked when the module loads: the table must be a layout (rows 0..n-1 once each, MR grid
// components 0..k-1 once each), else every derived place would be silently wrong.
{
  const rows = CHANNELS.map((c) => c.lutRow).sort((a, b) => a - b);
  const texels = CHANNELS.filter((c) => c.grid === 'mr').map((c) => c.texel as number);
  if (rows.some((r, i) => r !== i)) throw new Error('channel table: LUT rows must be 0..n-1');
  if (new Set(texels).size !== texels.length || texels.length > 4)
    throw new Error('channel table: MR grid texel components must be distinct, at most four');
}
