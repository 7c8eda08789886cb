// Lint: typescript-eslint recommended, zero warnings, and the layering of STYLE.md as an
// allow-list (eslint/layers.js): app/shared is pure, the renderer never imports Node or
// Electron, the preload only bridges, main and signaling never import the page.
import js from '@eslint/js';
import tseslint from 'typescript-eslint';
import { layersPlugin } from './eslint/layers.js';

/** Globals only a page has. */
const DOM_GLOBALS = [
  'window',
  'document',
  'navigator',
  'location',
  'localStorage',
  'sessionStorage',
  'indexedDB',
  'requestAnimationFrame',
  'cancelAnimationFrame',
  'HTMLElement',
  'Element',
  'HTMLCanvasElement',
  'WebGL2RenderingContext',
  'ResizeObserver',
  'alert',
];
/** Globals only Node has. */
const NODE_GLOBALS = ['process', 'require', 'Buffer', '__dirname', '__filename'];

export default tseslint.config(
  {
    ignores: [
      'node_modules/**',
      'dist/**',
      'app/main/dist/**',
      '.cache/**',
      'test-results/**',
      'docs/**',
      // Sources linted by tests/unit/layering.test.ts as if they stood elsewhere.
      'tests/fixtures/**',
    ],
  },
  js.configs.recommended,
  ...tseslint.configs.recommended,
  {
    languageOptions: { ecmaVersion: 2023, sourceType: 'module' },
    rules: {
      '@typescript-eslint/no-unused-vars': [
        'error',
        { argsIgnorePattern: '^_', varsIgnorePattern: '^_' },
      ],
      '@typescript-eslint/no-explicit-any': 'error',
      'prefer-const': 'error',
      '@typescript-eslint/ban-ts-comment': [
        'error',
        { 'ts-expect-error': 'allow-with-description', minimumDescriptionLength: 10 },
      ],
      'no-restricted-syntax': [
        'error',
        {
          selector: "CallExpression[callee.property.name='waitForTimeout']",
          message: 'Wait for an explicit signal, never a sleep.',
        },
      ],
    },
  },
  {
    // Layers as an allow-list (eslint/layers.js): what each folder MAY import.
    files: ['**/*.ts'],
    plugins: { atrium: layersPlugin },
    rules: { 'atrium/layers': 'error' },
  },
  {
    // app/shared runs in every runtime: no DOM, Node or Electron globals (its tsconfig has no
    // DOM library either: tsconfig.shared.json).
    files: ['app/shared/**/*.ts'],
    rules: {
      'no-restricted-globals': ['error', ...DOM_GLOBALS, ...NODE_GLOBALS],
    },
  },
  {
    // The importer's core runs in Node and in the browser's import worker.
    files: ['preprocess/import/*.ts'],
    ignores: [
      'preprocess/import/node*.ts',
      'preprocess/import/exportPhantom.ts',
      'preprocess/import/writeFormats.ts',
    ],
    rules: { 'no-restricted-globals': ['error', ...DOM_GLOBALS, ...NODE_GLOBALS] },
  },
  {
    files: ['signaling/**/*.ts'],
    rules: { 'no-restricted-globals': ['error', ...DOM_GLOBALS] },
  },
);
