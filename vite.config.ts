import { defineConfig, type Plugin } from 'vite';
import { copyFileSync, mkdirSync } from 'node:fs';
import { join, resolve } from 'node:path';
import { fileURLToPath } from 'node:url';

const root = fileURLToPath(new URL('./app/renderer', import.meta.url));
const outDir = fileURLToPath(new URL('./dist/web', import.meta.url));

/**
 * The itk-wasm pipelines the in-app import runs (app/renderer/import/browserBackend.ts), copied
 * from node_modules to dist/web/pipelines/<package>/ so they load from our own origin; and the
 * licence of the fonts the report's PDF embeds, to dist/web/licenses/.
 */
export const IMPORT_PIPELINES: Record<string, { from: string; names: string[] }> = {
  'image-io': {
    from: 'node_modules/@itk-wasm/image-io/dist/pipelines',
    names: ['nifti-read-image', 'nrrd-read-image', 'meta-read-image', 'gdcm-read-image'],
  },
  dicom: { from: 'node_modules/@itk-wasm/dicom/dist/pipelines', names: ['read-dicom-tags'] },
  elastix: {
    from: 'node_modules/@itk-wasm/elastix/dist/pipelines',
    names: ['elastix', 'transformix', 'default-parameter-map'],
  },
};

function importPipelines(): Plugin {
  // Where this build writes (`--outDir` may name another folder than dist/web).
  let out = outDir;
  return {
    name: 'atrium-import-pipelines',
    apply: 'build',
    configResolved(config) {
      out = resolve(config.root, config.build.outDir);
    },
    writeBundle() {
      // The report's fonts (DejaVu Sans, emitted as assets) ship with their licence notice.
      mkdirSync(join(out, 'licenses'), { recursive: true });
      copyFileSync(
        'node_modules/dejavu-fonts-ttf/LICENSE',
        join(out, 'licenses', 'dejavu-fonts-LICENSE.txt'),
      );
      for (const [dir, { from, names }] of Object.entries(IMPORT_PIPELINES)) {
        mkdirSync(join(out, 'pipelines', dir), { recursive: true });
        for (const n of names)
          for (const ext of ['.js', '.wasm.zst'])
            copyFileSync(join(from, n + ext), join(out, 'pipelines', dir, n + ext));
      }
    },
  };
}

export default defineConfig({
  root,
  // Relative base: the same build runs from any static host path and from Electron's app:// scheme.
  base: './',
  plugins: [importPipelines()],
  build: {
    outDir,
    emptyOutDir: true,
    target: 'es2022',
    // No inline scripts or eval so the strict CSP holds.
    modulePreload: { polyfill: false },
    assetsInlineLimit: 0,
    chunkSizeWarningLimit: 1500,
  },
  worker: { format: 'es' },
  server: { fs: { allow: [fileURLToPath(new URL('.', import.meta.url))] } },
  clearScreen: false,
});
