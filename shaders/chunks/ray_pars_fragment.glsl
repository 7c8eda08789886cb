// Ray set-up shared by every volume variant. The CPU twin is app/shared/render/cpuRaycast.ts:
// keep the two in step (same intersection, same sample positions, same compositing).
uniform mat4 uWorldToTex;   // world (mm) → texture coordinates, texel centres at (i + 0.5) / n
uniform float uStepMm;      // sample spacing along the ray, world millimetres
uniform float uRefStepMm;   // step for which the lookup table's opacities are defined
uniform int uMaxSteps;
uniform vec3 uBackground;

// Entry and exit parameters (mm along the unit world ray) of the unit box; x > y when missed.
// Zero direction components get a huge finite reciprocal so the slab test needs no Inf.
vec2 intersectUnitBox(vec3 origin, vec3 dir) {
  vec3 safeDir = mix(dir, vec3(1e-30), lessThan(abs(dir), vec3(1e-30)));
  vec3 inv = 1.0 / safeDir;
  vec3 t0 = (vec3(0.0) - origin) * inv;
  vec3 t1 = (vec3(1.0) - origin) * inv;
  vec3 tMin = min(t0, t1);
  vec3 tMax = max(t0, t1);
  return vec2(max(max(tMin.x, tMin.y), tMin.z), min(min(tMax.x, tMax.y), tMax.z));
}
