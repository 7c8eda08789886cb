/** The layering rules of STYLE.md are enforced by lint, not by convention. */
import { describe, expect, it } from 'vitest';
import { ESLint } from 'eslint';

const eslint = new ESLint();
const problems = async (code: string, filePath: string) =>
  (await eslint.lintText(code, { filePath }))[0]!.messages.map((m) => m.ruleId);

describe('layering lint', () => {
  it('app/shared may not import Node, Electron or three, nor touch the DOM', async () => {
    expect(
      await problems(
        "import { readFileSync } from 'node:fs';\nexport const f = readFileSync;\n",
        'app/shared/x.ts',
      ),
    ).toContain('no-restricted-imports');
    expect(
      await problems("import { app } from 'electron';\nexport const a = app;\n", 'app/shared/x.ts'),
    ).toContain('no-restricted-imports');
    expect(await problems('export const t = () => document.title;\n', 'app/shared/x.ts')).toContain(
      'no-restricted-globals',
    );
  });
  it('the renderer may not import Node modules', async () => {
    expect(
      await problems(
        "import { join } from 'node:path';\nexport const j = join;\n",
        'app/renderer/x.ts',
      ),
    ).toContain('no-restricted-imports');
  });
  it('pure code passes', async () => {
    expect(
      await problems(
        'export const add = (a: number, b: number): number => a + b;\n',
        'app/shared/x.ts',
      ),
    ).toEqual([]);
  });
});
