/** Bundle Electron main (ESM) and the sandboxed preload (CommonJS) into app/main/dist. */
import { build } from 'esbuild';

await build({
  // main, and the worker thread File ▸ Import runs in (importThread.ts finds it beside main.js).
  entryPoints: ['app/main/main.ts', 'app/main/importWorker.ts'],
  outdir: 'app/main/dist',
  bundle: true,
  platform: 'node',
  format: 'esm',
  target: 'node20',
  // The native module and the itk-wasm pipelines (which load their .wasm files from their own
  // package folders) stay real imports from node_modules.
  external: [
    'electron',
    'better-sqlite3',
    'better-sqlite3-multiple-ciphers',
    'itk-wasm',
    '@itk-wasm/*',
  ],
  logLevel: 'warning',
});
await build({
  entryPoints: ['app/preload/preload.ts'],
  outfile: 'app/main/dist/preload.cjs',
  bundle: true,
  platform: 'node',
  format: 'cjs',
  target: 'node20',
  external: ['electron'],
  logLevel: 'warning',
});
