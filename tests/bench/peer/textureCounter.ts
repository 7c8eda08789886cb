/**
 * An init script (a string run in the page before its own scripts) that counts the bytes of every
 * texture a page allocates: texImage3D/texStorage3D/texImage2D/texStorage2D at level 0 set a
 * texture's size, deleteTexture drops it. `window.__textures()` gives the live totals.
 */
export const TEXTURE_COUNTER = `(() => {
  const P = WebGL2RenderingContext.prototype;
  const live = new Map();
  const BPP = { 0x8229: 1, 0x822b: 2, 0x8058: 4, 0x1908: 4, 0x1907: 3, 0x1903: 1, 0x8227: 2,
    0x822d: 2, 0x822e: 4, 0x8230: 8, 0x881a: 8, 0x8814: 16, 0x8d7c: 4, 0x8d7d: 8, 0x8232: 1,
    0x8234: 2, 0x8236: 4, 0x8051: 3, 0x8c43: 4, 0x1909: 1, 0x190a: 2 };
  const bound = (gl, target) => gl.getParameter(target === gl.TEXTURE_3D ? gl.TEXTURE_BINDING_3D
    : target === gl.TEXTURE_2D_ARRAY ? gl.TEXTURE_BINDING_2D_ARRAY : gl.TEXTURE_BINDING_2D);
  const note = (gl, target, level, internal, w, h, d) => {
    if (level !== 0) return;
    const tex = bound(gl, target);
    if (tex) live.set(tex, { bytes: w * h * d * (BPP[internal] ?? 4), is3d: target === gl.TEXTURE_3D });
  };
  const t3 = P.texImage3D;
  P.texImage3D = function (target, level, internal, w, h, d, ...rest) {
    note(this, target, level, internal, w, h, d);
    return t3.call(this, target, level, internal, w, h, d, ...rest);
  };
  const s3 = P.texStorage3D;
  P.texStorage3D = function (target, levels, internal, w, h, d) {
    note(this, target, 0, internal, w, h, d);
    return s3.call(this, target, levels, internal, w, h, d);
  };
  const t2 = P.texImage2D;
  P.texImage2D = function (target, level, internal, a, b, ...rest) {
    if (typeof a === 'number' && typeof b === 'number') note(this, target, level, internal, a, b, 1);
    return t2.call(this, target, level, internal, a, b, ...rest);
  };
  const s2 = P.texStorage2D;
  P.texStorage2D = function (target, levels, internal, w, h) {
    note(this, target, 0, internal, w, h, 1);
    return s2.call(this, target, levels, internal, w, h);
  };
  const del = P.deleteTexture;
  P.deleteTexture = function (tex) {
    live.delete(tex);
    return del.call(this, tex);
  };
  window.__textures = () => {
    let total = 0, tex3d = 0;
    for (const t of live.values()) { total += t.bytes; if (t.is3d) tex3d += t.bytes; }
    return { total, tex3d };
  };
})();`;
