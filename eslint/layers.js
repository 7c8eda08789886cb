// The layering of STYLE.md as an allow-list (VS Code's code-layering rule is the model): each
// layer names the folders and the npm packages it MAY import; anything else fails lint. A
// layer is the longest folder prefix that matches a file; files under no layer (tests, scripts,
// configuration) may import anything. Relative specifiers are resolved against the importing
// file, so `../../renderer/x.ts` is judged by where it lands, not by how it is spelt.
import { builtinModules } from 'node:module';
import path from 'node:path';

const NODE = ['node:*', ...builtinModules];
const YJS = ['yjs', 'lib0', 'lib0/*', 'y-protocols', 'y-protocols/*'];

/** The importer's portable core (runs in Node and in the browser's Web Worker): no Node. */
const PORTABLE_IMPORTER = {
  folder: 'preprocess/import',
  except: [/^preprocess\/import\/node/, /^preprocess\/import\/(exportPhantom|writeFormats)\.ts$/],
};

/** The export's portable core (the DICOM objects and DICOMweb out): no Node. */
const PORTABLE_EXPORT = { folder: 'preprocess/export', except: [/^preprocess\/export\/node/] };

/** What the page may import of npm: DOM, WebGL and the sync providers. */
const PAGE = [...YJS, 'three', 'three/*', 'y-webrtc', 'y-websocket'];

/**
 * The renderer's rooms (app/renderer/CONTEXT.md), lowest first: a room may import itself and the
 * rooms before it, never one after it, so no two rooms import each other, directly or round a
 * loop. The page's entry, main.ts at app/renderer's root, may import every room.
 */
export const RENDERER_ROOMS = [
  'dom',
  'load',
  'gpu',
  'scene',
  'study',
  'collab',
  'context',
  'import',
  'plan',
  'ui',
  'boot',
  'probe',
];
const upTo = (room) =>
  RENDERER_ROOMS.slice(0, RENDERER_ROOMS.indexOf(room) + 1).map((r) => `app/renderer/${r}`);
const ROOM_LAYERS = Object.fromEntries(
  RENDERER_ROOMS.filter((r) => r !== 'import').map((r) => [
    `app/renderer/${r}`,
    { folders: [...upTo(r), 'app/shared', 'shaders'], packages: PAGE },
  ]),
);

/** Folder → what it may import. Order does not matter: the longest matching folder wins. */
export const LAYERS = {
  // Pure: every runtime. Only pure npm packages.
  'app/shared': { folders: ['app/shared'], packages: YJS },
  // The closure plan, and the report's PDF writer (reportPdf.ts): pdf-lib and its fontkit are
  // pure JavaScript (no DOM, no Node), so the page and Node make the same PDF.
  'app/shared/plan': {
    folders: ['app/shared'],
    packages: [...YJS, 'pdf-lib', '@pdf-lib/fontkit'],
  },
  // The schema's floor (field tables, value checks, channels, limits): every layer that may
  // import app/shared may import it; it imports only math/, so nothing in app/shared loops
  // through it, and no package.
  'app/shared/schema': { folders: ['app/shared/schema', 'app/shared/math'], packages: [] },
  // Vector and matrix math, below the schema: imports nothing else.
  'app/shared/math': { folders: ['app/shared/math'], packages: [] },
  // The page (Electron window or browser build): DOM, WebGL, the sync providers. Its root holds
  // only the entry; each room below it is a layer of its own.
  'app/renderer': { folders: ['app/renderer', 'app/shared', 'shaders'], packages: PAGE },
  ...ROOM_LAYERS,
  // The plan room also takes the report PDF's fonts, as assets of the build (plan/reportPdfPage.ts).
  'app/renderer/plan': {
    ...ROOM_LAYERS['app/renderer/plan'],
    packages: [...PAGE, 'dejavu-fonts-ttf/*'],
  },
  // The in-app import (the importer's portable core in a Web Worker), and the page's DICOMweb:
  // Open from PACS, and Send Plan to PACS… (the export's portable core).
  'app/renderer/import': {
    folders: [...upTo('import'), 'app/shared', PORTABLE_IMPORTER, PORTABLE_EXPORT],
    packages: [...YJS, 'itk-wasm', '@itk-wasm/*'],
  },
  // The preload only bridges.
  'app/preload': { folders: ['app/preload', 'app/shared'], packages: ['electron'] },
  // Electron main: Node, Electron, SQLite, and the importer on a worker thread. Its SQLite is the
  // cipher binding only (the store is encrypted at rest, issue 33): plain better-sqlite3 is not
  // allowed here, so no module can open an unencrypted store by habit.
  'app/main': {
    folders: ['app/main', 'app/shared', 'preprocess'],
    packages: [...NODE, ...YJS, 'electron', 'better-sqlite3-multiple-ciphers'],
  },
  // The signaling server and relay: Node, the socket library and the Redis client, never the app's UI.
  signaling: { folders: ['signaling', 'app/shared'], packages: [...NODE, ...YJS, 'ws', 'ioredis'] },
  // Preprocessing in Node (CLIs, file I/O).
  preprocess: {
    folders: ['preprocess', 'app/shared'],
    packages: [...NODE, 'itk-wasm', '@itk-wasm/*', 'dcmjs'],
  },
  // Its portable core: no Node.
  'preprocess/import': {
    folders: [PORTABLE_IMPORTER, 'app/shared'],
    packages: ['itk-wasm', '@itk-wasm/*'],
  },
  // The export's portable core: the DICOM objects (dcmjs) and DICOMweb out (the importer's client).
  'preprocess/export': {
    folders: [PORTABLE_EXPORT, PORTABLE_IMPORTER, 'app/shared'],
    packages: ['dcmjs'],
  },
};
// The Node-only files of the importer and the export are the preprocess layer's, not the core's.
const NODE_FILES = [PORTABLE_IMPORTER, PORTABLE_EXPORT];

/** The layer of a repo-relative file path, or null. */
export function layerOf(file) {
  if (
    NODE_FILES.some((p) => file.startsWith(`${p.folder}/`) && p.except.some((re) => re.test(file)))
  )
    return 'preprocess';
  let best = null;
  for (const name of Object.keys(LAYERS))
    if ((file === name || file.startsWith(`${name}/`)) && (!best || name.length > best.length))
      best = name;
  return best;
}

const inFolder = (file, f) =>
  typeof f === 'string'
    ? file === f || file.startsWith(`${f}/`)
    : (file === f.folder || file.startsWith(`${f.folder}/`)) &&
      !f.except.some((re) => re.test(file));

const packageMatches = (spec, pattern) => {
  if (pattern.endsWith('/*')) return spec.startsWith(pattern.slice(0, -1));
  if (pattern.endsWith(':*')) return spec.startsWith(pattern.slice(0, -1));
  return spec === pattern;
};

/** Why `spec` may not be imported from `file` (repo-relative), or null when it may. */
export function forbidden(file, spec, root) {
  const layer = layerOf(file);
  if (!layer) return null;
  const rule = LAYERS[layer];
  if (spec.startsWith('.') || spec.startsWith('/')) {
    const target = path
      .relative(root, path.resolve(root, path.dirname(file), spec.replace(/\?.*$/, '')))
      .split(path.sep)
      .join('/');
    if (rule.folders.some((f) => inFolder(target, f))) return null;
    return `${layer} may not import ${target} (it may import ${rule.folders
      .map((f) => (typeof f === 'string' ? f : `${f.folder} (portable core)`))
      .join(', ')})`;
  }
  if (rule.packages.some((p) => packageMatches(spec, p))) return null;
  return `${layer} may not import the package "${spec}" (allowed: ${
    rule.packages.filter((p) => !builtinModules.includes(p)).join(', ') || 'none'
  })`;
}

/** The ESLint plugin: `atrium/layers` checks every import, export-from and import(). */
export const layersPlugin = {
  rules: {
    layers: {
      meta: { type: 'problem', schema: [], messages: { forbidden: '{{why}}' } },
      create(context) {
        const root = context.cwd;
        const file = path.relative(root, context.filename).split(path.sep).join('/');
        const check = (node) => {
          const spec = node.source?.value;
          if (typeof spec !== 'string') return;
          const why = forbidden(file, spec, root);
          if (why) context.report({ node: node.source, messageId: 'forbidden', data: { why } });
        };
        return {
          ImportDeclaration: check,
          ExportNamedDeclaration: check,
          ExportAllDeclaration: check,
          ImportExpression: check,
        };
      },
    },
  },
};
