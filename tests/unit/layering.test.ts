/**
 * The layering of STYLE.md is enforced by lint (an allow-list: eslint/layers.js) and by a
 * DOM-free tsconfig for app/shared and signaling, not by convention. Small fixture files
 * (tests/fixtures/layering/) are linted as if they stood in a layer's folder.
 */
import { readFileSync } from 'node:fs';
import { describe, expect, it } from 'vitest';
import { ESLint } from 'eslint';
import ts from 'typescript';

const eslint = new ESLint({ ignore: false });
const fixture = (name: string) => readFileSync(`tests/fixtures/layering/${name}.ts`, 'utf8');
/** The rules a fixture breaks when it stands at `at`. */
const broken = async (name: string, at: string) =>
  (await eslint.lintText(fixture(name), { filePath: at }))[0]!.messages.map(
    (m) => `${m.ruleId}: ${m.message}`,
  );

describe('layering lint (allow-list)', () => {
  it('main may not import the renderer', async () => {
    expect(await broken('mainImportsRenderer', 'app/main/fixture.ts')).toEqual([
      expect.stringMatching(/^atrium\/layers: app\/main may not import app\/renderer\/viewer\.ts/),
    ]);
  });
  it('signaling may not import the renderer', async () => {
    expect(await broken('signalingImportsRenderer', 'signaling/fixture.ts')).toEqual([
      expect.stringMatching(/^atrium\/layers: signaling may not import app\/renderer\/viewer\.ts/),
    ]);
  });
  it('app/shared may not import y-webrtc (a browser transport), nor Node or Electron', async () => {
    expect(await broken('sharedImportsWebrtc', 'app/shared/fixture.ts')).toEqual([
      expect.stringMatching(/^atrium\/layers: app\/shared may not import the package "y-webrtc"/),
    ]);
    for (const spec of ['node:fs', 'electron', 'three'])
      expect(
        await eslint.lintText(`import * as x from '${spec}';\nexport const y = x;\n`, {
          filePath: 'app/shared/fixture.ts',
        }),
      ).toMatchObject([{ errorCount: 1 }]);
  });
  it('app/shared may not touch DOM globals: lint and its tsconfig both refuse', async () => {
    const lint = await broken('sharedUsesDom', 'app/shared/fixture.ts');
    for (const g of ['requestAnimationFrame', 'HTMLElement', 'localStorage'])
      expect(
        lint.some((m) => m.startsWith('no-restricted-globals') && m.includes(g)),
        g,
      ).toBe(true);
    // The DOM-free compiler options of tsconfig.shared.json.
    const cfg = ts.getParsedCommandLineOfConfigFile(
      'tsconfig.shared.json',
      {},
      {
        ...ts.sys,
        onUnRecoverableConfigFileDiagnostic: () => undefined,
      },
    )!;
    const program = ts.createProgram(['tests/fixtures/layering/sharedUsesDom.ts'], {
      ...cfg.options,
      noEmit: true,
    });
    const names = ts
      .getPreEmitDiagnostics(program)
      .map((d) => ts.flattenDiagnosticMessageText(d.messageText, '\n'));
    for (const g of ['requestAnimationFrame', 'HTMLElement', 'localStorage'])
      expect(
        names.some((n) => n.includes(`Cannot find name '${g}'`)),
        g,
      ).toBe(true);
  });
  it('what each layer may import passes', async () => {
    expect(await broken('allowedRenderer', 'app/renderer/fixture.ts')).toEqual([]);
    expect(await broken('allowedMain', 'app/main/fixture.ts')).toEqual([]);
    expect(await broken('allowedSignaling', 'signaling/fixture.ts')).toEqual([]);
    expect(await broken('allowedShared', 'app/shared/fixture.ts')).toEqual([]);
  });
  it('main opens SQLite through the cipher binding only (the store is encrypted, issue 33)', async () => {
    const [r] = await eslint.lintText(
      "import Database from 'better-sqlite3';\nexport const d = Database;\n",
      { filePath: 'app/main/x.ts' },
    );
    expect(r!.messages.map((m) => m.message)).toEqual([
      expect.stringMatching(/^app\/main may not import the package "better-sqlite3"/),
    ]);
  });
  it("a renderer room imports only the rooms before it (app/renderer/CONTEXT.md), so they can't loop", async () => {
    const at = async (code: string, filePath: string) =>
      (await eslint.lintText(code, { filePath }))[0]!.messages.map((m) => m.message);
    const uses = (spec: string) => `import * as m from '${spec}';\nexport const x = m;\n`;
    expect(await at(uses('../dom/dom.ts'), 'app/renderer/collab/x.ts')).toEqual([]);
    expect(await at(uses('../boot/mountPanels.ts'), 'app/renderer/probe/x.ts')).toEqual([]);
    expect(await at(uses('../ui/planPanel.ts'), 'app/renderer/plan/x.ts')).toEqual([
      expect.stringMatching(/^app\/renderer\/plan may not import app\/renderer\/ui\/planPanel\.ts/),
    ]);
    expect(await at(uses('../collab/panel.ts'), 'app/renderer/dom/x.ts')).toEqual([
      expect.stringMatching(/^app\/renderer\/dom may not import app\/renderer\/collab\/panel\.ts/),
    ]);
    // Nothing imports the entry.
    expect(await at(uses('../main.ts'), 'app/renderer/ui/x.ts')).toHaveLength(1);
  });
  it('the renderer may not import Node, and the importer core stays portable', async () => {
    const at = async (code: string, filePath: string) =>
      (await eslint.lintText(code, { filePath }))[0]!.errorCount;
    expect(
      await at("import { join } from 'node:path';\nexport const j = join;\n", 'app/renderer/x.ts'),
    ).toBe(1);
    expect(
      await at(
        "import { readFileSync } from 'node:fs';\nexport const r = readFileSync;\n",
        'preprocess/import/x.ts',
      ),
    ).toBe(1);
    expect(
      await at(
        "import { readFileSync } from 'node:fs';\nexport const r = readFileSync;\n",
        'preprocess/import/nodeIo.ts',
      ),
    ).toBe(0);
  });
});
