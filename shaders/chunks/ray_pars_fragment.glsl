// Ray set-up shared by every volume variant. The CPU twin is app/shared/render/cpuRaycast.ts:
// keep the two in step (same intersection, same sample positions, same compositing).
uniform mat4 uWorldToTex;   // world (mm) → MR texture coordinates, texel centres at (i + 0.5) / n
uniform float uStepMm;      // sample spacing along the ray, world millimetres
uniform float uRefStepMm;   // step for which the lookup tables' opacities are defined
uniform int uMaxSteps;
uniform float uEarlyStop;   // a ray stops once its opacity reaches this (early ray termination)
uniform vec3 uBackground;
uniform vec3 uCropMin;      // box crop in MR texture space (default 0…1)
uniform vec3 uCropMax;
#if NUM_CLIP_PLANES > 0
uniform vec4 uClipPlanes[NUM_CLIP_PLANES]; // world: keep dot(n, p) + d >= 0
#endif

// Entry and exit parameters (mm along the unit world ray) of an axis-aligned box; x > y when
// missed. Zero direction components get a huge finite reciprocal so the slab test needs no Inf.
vec2 intersectBox(vec3 origin, vec3 dir, vec3 lo, vec3 hi) {
  vec3 safeDir = mix(dir, vec3(1e-30), lessThan(abs(dir), vec3(1e-30)));
  vec3 inv = 1.0 / safeDir;
  vec3 t0 = (lo - origin) * inv;
  vec3 t1 = (hi - origin) * inv;
  vec3 tMin = min(t0, t1);
  vec3 tMax = max(t0, t1);
  return vec2(max(max(tMin.x, tMin.y), tMin.z), min(min(tMax.x, tMax.y), tMax.z));
}

// Clip [tNear, tFar] of the world ray o + t·d by the clipping planes.
vec2 clipSpan(vec2 span, vec3 o, vec3 d) {
#if NUM_CLIP_PLANES > 0
  for (int i = 0; i < NUM_CLIP_PLANES; i++) {
    vec4 pl = uClipPlanes[i];
    float f0 = dot(pl.xyz, o) + pl.w;
    float fd = dot(pl.xyz, d);
    if (abs(fd) < 1e-12) {
      if (f0 < 0.0) span = vec2(1.0, 0.0);
    } else {
      float tc = -f0 / fd;
      if (fd > 0.0) span.x = max(span.x, tc);
      else span.y = min(span.y, tc);
    }
  }
#endif
  return span;
}

#ifdef USE_JITTER
uniform uint uJitterSeed;
// Integer hash (Jarzynski & Olano 2020, "Hash Functions for GPU Rendering": pcg-like mixing);
// identical arithmetic on the CPU in cpuRaycast.ts.
float jitterOffset(uvec2 pixel) {
  uint h = pixel.x * 1664525u + pixel.y * 22695477u + uJitterSeed * 2654435761u;
  h ^= h >> 16u; h *= 0x7feb352du; h ^= h >> 15u; h *= 0x846ca68bu; h ^= h >> 16u;
  return float(h >> 8u) / 16777216.0;
}
#endif
