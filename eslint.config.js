// Lint: typescript-eslint recommended, zero warnings, and the layering rules of STYLE.md —
// app/shared is pure (no DOM, Node or Electron), the renderer never imports Node or Electron,
// the preload only bridges.
import js from '@eslint/js';
import tseslint from 'typescript-eslint';

const nodeModules = [
  'node:*',
  'fs',
  'fs/*',
  'path',
  'os',
  'crypto',
  'child_process',
  'http',
  'https',
  'net',
  'url',
  'zlib',
  'worker_threads',
  'stream',
  'util',
  'module',
];
const restrict = (patterns, message) => ({ patterns: [{ group: patterns, message }] });

export default tseslint.config(
  {
    ignores: [
      'node_modules/**',
      'dist/**',
      'app/main/dist/**',
      '.cache/**',
      'test-results/**',
      'docs/**',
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
    files: ['app/shared/**/*.ts'],
    rules: {
      'no-restricted-imports': [
        'error',
        restrict(
          [
            ...nodeModules,
            'electron',
            'three',
            'three/*',
            '**/renderer/**',
            '**/main/**',
            '**/preload/**',
            '**/preprocess/**',
          ],
          'app/shared is pure: no DOM, Node, Electron or three.js.',
        ),
      ],
      'no-restricted-globals': [
        'error',
        'window',
        'document',
        'navigator',
        'location',
        'process',
        'require',
        'Buffer',
        '__dirname',
      ],
    },
  },
  {
    files: ['app/renderer/**/*.ts'],
    rules: {
      'no-restricted-imports': [
        'error',
        restrict(
          [...nodeModules, 'electron', '**/main/**', '**/preprocess/**'],
          'The renderer runs in the page: no Node or Electron.',
        ),
      ],
    },
  },
  {
    // The in-app import runs the importer's portable modules in a Web Worker (DESIGN.md).
    files: ['app/renderer/import/**/*.ts'],
    rules: {
      'no-restricted-imports': [
        'error',
        restrict(
          [
            ...nodeModules,
            'electron',
            '**/main/**',
            '**/preprocess/*.ts',
            '**/preprocess/cli/**',
            '**/preprocess/import/node*',
            '**/preprocess/import/exportPhantom*',
            '**/preprocess/import/writeFormats*',
          ],
          'The import worker runs in the page: the portable importer modules only.',
        ),
      ],
    },
  },
  {
    // The importer's core runs in Node and in the browser's import worker: no Node imports.
    files: ['preprocess/import/*.ts'],
    ignores: [
      'preprocess/import/node*.ts',
      'preprocess/import/exportPhantom.ts',
      'preprocess/import/writeFormats.ts',
    ],
    rules: {
      'no-restricted-imports': [
        'error',
        restrict(
          [...nodeModules, 'electron', '**/studyFs*', '**/import/node*'],
          'The importer core is portable (Node and the Web Worker): Node only in nodeIo/nodeImport.',
        ),
      ],
      'no-restricted-globals': ['error', 'window', 'document', 'process', 'require', 'Buffer'],
    },
  },
  {
    files: ['app/preload/**/*.ts'],
    rules: {
      'no-restricted-imports': [
        'error',
        restrict(
          [...nodeModules, '**/renderer/**', '**/preprocess/**'],
          'The preload only bridges: electron and app/shared only.',
        ),
      ],
    },
  },
);
