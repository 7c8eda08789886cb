// One slice of the precomputed gradient (app/renderer/gradientTexture.ts): central differences
// of the MR intensity at each voxel centre, by texel fetches clamped at the edges (as a linear
// sample at p ± one voxel is there), in RGB of a half-float target (A unused): no 8-bit
// quantization, so the filtered gradient is the CPU twin's (app/shared/render/gradientVolume.ts)
// to float precision.
precision highp float;
precision highp int;
precision highp sampler3D;

uniform sampler3D uSrc;
uniform int uLayer;
uniform int uComponent;
out vec4 outColor;

float at(ivec3 c, ivec3 n) {
  return texelFetch(uSrc, clamp(c, ivec3(0), n - 1), 0)[uComponent];
}

void main() {
  ivec3 n = textureSize(uSrc, 0);
  ivec3 c = ivec3(ivec2(gl_FragCoord.xy), uLayer);
  vec3 d = vec3(
    at(c + ivec3(1, 0, 0), n) - at(c - ivec3(1, 0, 0), n),
    at(c + ivec3(0, 1, 0), n) - at(c - ivec3(0, 1, 0), n),
    at(c + ivec3(0, 0, 1), n) - at(c - ivec3(0, 0, 1), n));
  outColor = vec4(d, 1.0);
}
