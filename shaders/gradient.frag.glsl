// One slice of the precomputed gradient (app/renderer/gpu/gradientTexture.ts): central differences
// of the MR intensity at each voxel centre, by texel fetches clamped at the edges (as a linear
// sample at p ± one voxel is there), in RGB (A unused). A difference of 8-bit values is a whole
// number m/255: in an RGBA8 target (uUnorm8) it is the code m + 128, exact for |m| ≤ 127 and
// clamped beyond (gradientVolume.ts gradientEncoding says when a phase may be kept so); in a
// half-float target it is m/255 itself. Either way the filtered gradient is the CPU twin's
// (app/shared/render/gradientVolume.ts) to float precision.
precision highp float;
precision highp int;
precision highp sampler3D;

uniform sampler3D uSrc;
uniform int uLayer;
uniform int uComponent;
uniform bool uUnorm8;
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
  outColor = uUnorm8 ? vec4((clamp(round(d * 255.0), -127.0, 127.0) + 128.0) / 255.0, 1.0) : vec4(d, 1.0);
}
