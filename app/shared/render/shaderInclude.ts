/**
 * Resolve `#include <chunk_name>` against a table of named chunks, emitting `#line` directives
 * so a compile error points at the chunk and line it came from (GLSL ES 3.00 §3.4:
 * `#line line source-string-number`; the source number indexes `sources`).
 */
export interface ResolvedShader {
  code: string;
  /** sources[n] is the name of the file that `#line … n` refers to (0 = the main file). */
  sources: string[];
}

const INCLUDE = /^[ \t]*#include[ \t]+<([a-z0-9_]+)>[ \t]*$/;

export function resolveIncludes(
  mainName: string,
  main: string,
  chunks: Readonly<Record<string, string>>,
): ResolvedShader {
  const sources = [mainName];
  const expand = (src: string, sourceIndex: number, stack: string[]): string[] => {
    const out: string[] = [];
    src.split('\n').forEach((line, i) => {
      const m = INCLUDE.exec(line);
      if (!m) {
        out.push(line);
        return;
      }
      const name = m[1]!;
      const body = chunks[name];
      if (body === undefined)
        throw new Error(`${sources[sourceIndex]}:${i + 1}: unknown shader chunk <${name}>`);
      if (stack.includes(name))
        throw new Error(`shader chunk <${name}> includes itself (${[...stack, name].join(' → ')})`);
      let idx = sources.indexOf(name);
      if (idx < 0) idx = sources.push(name) - 1;
      out.push(
        `#line 1 ${idx}`,
        ...expand(body.replace(/\n$/, ''), idx, [...stack, name]),
        `#line ${i + 2} ${sourceIndex}`,
      );
    });
    return out;
  };
  return { code: ['#line 1 0', ...expand(main, 0, [])].join('\n'), sources };
}

/** Rewrite a driver's info log ("ERROR: 3:12: …") to name the chunk ("ray_pars_fragment:12"). */
export function annotateShaderLog(log: string, sources: readonly string[]): string {
  return log.replace(
    /(ERROR|WARNING): (\d+):(\d+):/g,
    (all, kind: string, src: string, line: string) => {
      const name = sources[Number(src)];
      return name ? `${kind}: ${name}:${line}:` : all;
    },
  );
}
