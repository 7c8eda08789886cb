/** The .glsl files of shaders/, bundled as strings, with chunks resolved by the shared resolver. */
import volumeVert from '../../../shaders/volume.vert.glsl?raw';
import volumeFrag from '../../../shaders/volume.frag.glsl?raw';
import sliceVert from '../../../shaders/slice.vert.glsl?raw';
import sliceFrag from '../../../shaders/slice.frag.glsl?raw';
import gradientVert from '../../../shaders/gradient.vert.glsl?raw';
import gradientFrag from '../../../shaders/gradient.frag.glsl?raw';
import { resolveIncludes, type ResolvedShader } from '../../shared/render/shaderInclude.ts';

const chunkFiles = import.meta.glob('../../../shaders/chunks/*.glsl', {
  query: '?raw',
  import: 'default',
  eager: true,
}) as Record<string, string>;
const chunks = Object.fromEntries(
  Object.entries(chunkFiles).map(([path, src]) => [path.replace(/^.*\/(\w+)\.glsl$/, '$1'), src]),
);

export function volumeShaders(): { vertex: ResolvedShader; fragment: ResolvedShader } {
  return {
    vertex: resolveIncludes('volume.vert.glsl', volumeVert, chunks),
    fragment: resolveIncludes('volume.frag.glsl', volumeFrag, chunks),
  };
}

export function sliceShaders(): { vertex: ResolvedShader; fragment: ResolvedShader } {
  return {
    vertex: resolveIncludes('slice.vert.glsl', sliceVert, chunks),
    fragment: resolveIncludes('slice.frag.glsl', sliceFrag, chunks),
  };
}

export function gradientShaders(): { vertex: ResolvedShader; fragment: ResolvedShader } {
  return {
    vertex: resolveIncludes('gradient.vert.glsl', gradientVert, chunks),
    fragment: resolveIncludes('gradient.frag.glsl', gradientFrag, chunks),
  };
}
