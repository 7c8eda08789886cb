// Fused 4D volume raycaster. Every discrete option is a #define chosen by volumeMaterialParams
// (app/shared/render/volumeParams.ts): a channel that is off costs no fetch.
//   CH_MR CH_LAA CH_MYO CH_RAV  channels on the MR grid (one RGBA8 texel; the component of each
//                                is TEXEL_<ID>, its lookup-table row ROW_<ID>: defines from the
//                                channel table, app/shared/study/channels.ts)
//   CH_US                        ultrasound, on its own grid through the registration
//   USE_TEMPORAL_INTERP USE_SHADING USE_JITTER USE_SKIPPING NUM_CLIP_PLANES COUNT_FETCHES
//   USE_FORWARD_GRADIENT         shading's gradient by forward differences (3 fetches, not 6)
//   USE_GRADIENT_TEXTURE         the phase's precomputed central differences (1 fetch; MR grid)
//   USE_OCCLUDER                 the virtual septal occluder, composited at its true depth
precision highp float;
precision highp int;
precision highp sampler3D;

#ifndef NUM_CLIP_PLANES
#define NUM_CLIP_PLANES 0
#endif

#if defined(CH_MR) || defined(CH_LAA) || defined(CH_MYO) || defined(CH_RAV)
#define USE_MR_GRID
#endif
#if defined(USE_SHADING) && !defined(USE_MR_GRID) && !defined(CH_US)
#undef USE_SHADING // nothing to shade: no channel is on
#endif

#ifdef COUNT_FETCHES
float gFetches = 0.0;
float gLutReads = 0.0;
#define FETCH_3D() gFetches += 1.0
#define LUT_READ() gLutReads += 1.0
#else
#define FETCH_3D()
#define LUT_READ()
#endif

#include <ray_pars_fragment>
#include <lut_pars_fragment>

vec4 fetch(sampler3D s, vec3 p) {
  FETCH_3D();
  return texture(s, p);
}

#ifdef USE_MR_GRID
uniform sampler3D uMrGrid0; // phase k
#ifdef USE_TEMPORAL_INTERP
uniform sampler3D uMrGrid1; // phase k + 1
uniform float uPhaseFrac;
#endif
vec4 mrTexel(vec3 p) {
  vec4 a = fetch(uMrGrid0, p);
#ifdef USE_TEMPORAL_INTERP
  a = mix(a, fetch(uMrGrid1, p), uPhaseFrac);
#endif
  return a;
}
#endif

#ifdef CH_US
uniform sampler3D uUs0;
uniform mat4 uWorldToUsTex; // MR world → US texture (inverse registration, then US grid)
#ifdef USE_TEMPORAL_INTERP
uniform sampler3D uUs1;
uniform float uUsFrac;
#endif
// Outside its own grid the ultrasound has no data: 0, and no fetch.
float usValue(vec3 q) {
  if (any(lessThan(q, vec3(0.0))) || any(greaterThan(q, vec3(1.0)))) return 0.0;
  float v = fetch(uUs0, q)[TEXEL_US];
#ifdef USE_TEMPORAL_INTERP
  v = mix(v, fetch(uUs1, q)[TEXEL_US], uUsFrac);
#endif
  return v;
}
#endif

#ifdef USE_SHADING
#ifdef USE_MR_GRID
#define SHADE_WORLD_TO_TEX uWorldToTex
#else
#define SHADE_WORLD_TO_TEX uWorldToUsTex
#endif
#endif
#include <shading_pars_fragment>
#include <occluder_pars_fragment>

#if defined(USE_SHADING) && defined(USE_GRADIENT_TEXTURE)
uniform sampler3D uGradTex; // gradient.frag.glsl's output for phase k
uniform float uGradOffset;  // what its texels hold at no difference: 128/255 in RGBA8, 0 in half float
#endif
#ifdef USE_SHADING
// What the gradient's differences span, in units of uGradStep: central differences (and the
// precomputed texture's) two, forward differences one.
#if defined(USE_FORWARD_GRADIENT) && !(defined(USE_MR_GRID) && defined(USE_GRADIENT_TEXTURE))
#define GRAD_SPAN 1.0
#else
#define GRAD_SPAN 2.0
#endif
#endif
#ifdef USE_SKIPPING
uniform sampler3D uOccupancy;        // one R8 texel per block: blocks to the nearest occupied one
uniform vec3 uBlocks;                // blocks per texture unit along each axis (voxels / block size)
uniform vec3 uOccupiedMin;           // the box around every occupied block, MR texture space
uniform vec3 uOccupiedMax;           //   (occupancy.ts occupiedBox; min > max when none is)
#endif

// The pixel's ray, formed as the CPU twin forms it: the far-plane point under the pixel centre.
// (The proxy box's interpolated position gave a direction in a face's plane when the camera
// lay in that plane — a face seen edge-on — and the ray then ran along the face.)
uniform mat4 uInvViewProj; // inverse of projection · view
uniform vec2 uViewport;    // drawing buffer, pixels
out vec4 outColor;

void main() {
  vec4 farH = uInvViewProj * vec4(gl_FragCoord.xy / uViewport * 2.0 - 1.0, 1.0, 1.0);
  vec3 dirWorld = normalize(farH.xyz / farH.w - cameraPosition);
  vec3 origin = (uWorldToTex * vec4(cameraPosition, 1.0)).xyz;
  vec3 dir = mat3(uWorldToTex) * dirWorld; // texture units per world millimetre
#ifdef CH_US
  vec3 usOrigin = (uWorldToUsTex * vec4(cameraPosition, 1.0)).xyz;
  vec3 usDir = mat3(uWorldToUsTex) * dirWorld;
#endif
  vec2 span = intersectBox(origin, dir, max(uCropMin, vec3(0.0)), min(uCropMax, vec3(1.0)));
  span = clipSpan(span, cameraPosition, dirWorld);
  float tNear = max(span.x, 0.0);
  float tFar = span.y;
#ifdef USE_JITTER
  float offset = jitterOffset(uvec2(gl_FragCoord.xy));
#else
  float offset = 0.5;
#endif
  vec4 accum = vec4(0.0);
#ifdef USE_OCCLUDER
  // The device first: volume samples behind an opaque device are never fetched; a translucent
  // one (the seed's TransSurf) is composited in depth order among the samples.
  float tHit = raymarchOccluder(cameraPosition, dirWorld);
  bool surfaceDone = tHit < 0.0;
  vec3 surfaceRgb = surfaceDone ? vec3(0.0) : occluderSurface(cameraPosition + dirWorld * tHit, dirWorld);
  if (tHit >= 0.0 && uOccOpacity >= 1.0) tFar = min(tFar, tHit);
#endif
  float samplesTaken = 0.0;
  float samplesInBox = tNear < tFar ? min(float(uMaxSteps), max(0.0, ceil((tFar - tNear) / uStepMm - offset))) : 0.0;
#ifdef USE_SKIPPING
  // Where the ray leaves the occupied block of the last sample looked up: a sample before it needs
  // no block of its own (one comparison a sample; the block, its texel and its exit only when
  // the ray enters the next block).
  float tBlockExit = -1.0;
  // A block's far faces along the ray, by the same near-zero direction rule as intersectBox.
  vec3 safeDir = mix(dir, vec3(1e-30), lessThan(abs(dir), vec3(1e-30)));
  vec3 invDir = 1.0 / safeDir;
  vec3 farSide = step(0.0, safeDir); // 1 where the ray leaves a block by its upper face
  vec3 blockSize = 1.0 / uBlocks;    // texture units
#endif
  float alphaExponent = uStepMm / uRefStepMm; // the composite's opacity correction
#ifdef USE_SHADING
  vec3 viewDir = -dirWorld;
  // Texture-space differences → world gradient in one product: transpose(J) (the chain rule, as
  // shade() says) times the differences' spacing, folded once per pixel rather than per sample.
  mat3 gradToWorld = transpose(mat3(SHADE_WORLD_TO_TEX)) *
    mat3(1.0 / (GRAD_SPAN * uGradStep.x), 0.0, 0.0,
         0.0, 1.0 / (GRAD_SPAN * uGradStep.y), 0.0,
         0.0, 0.0, 1.0 / (GRAD_SPAN * uGradStep.z));
#endif
  int i = 0;
  float tEnd = tFar;
#ifdef USE_SKIPPING
  // Outside the occupied blocks' box every sample would be skipped: begin at the regular sample
  // before its entry and end a step past its exit (the samples stay where they were; the one at
  // either edge is looked up as any other, so a rounding at the box's faces skips nothing).
  vec2 occupiedSpan = intersectBox(origin, dir, uOccupiedMin, uOccupiedMax);
  if (occupiedSpan.x > occupiedSpan.y) tEnd = tNear; // nothing on this ray can contribute
  else {
    i = max(0, int(ceil((occupiedSpan.x - tNear) / uStepMm - offset)) - 1);
    tEnd = min(tFar, occupiedSpan.y + uStepMm);
  }
#endif
  if (tNear < tEnd) {
    for (int iter = 0; iter < uMaxSteps; iter++) {
      if (i >= uMaxSteps) break;
      float t = tNear + (float(i) + offset) * uStepMm;
      if (t >= tEnd) break;
#ifdef USE_OCCLUDER
      if (!surfaceDone && t >= tHit) {
        accum.rgb += (1.0 - accum.a) * uOccOpacity * surfaceRgb;
        accum.a += (1.0 - accum.a) * uOccOpacity;
        surfaceDone = true;
      }
#endif
      vec3 p = origin + dir * t;
#ifdef USE_SKIPPING
      if (t >= tBlockExit) {
        vec3 block = floor(clamp(p, 0.0, 0.99999) * uBlocks);
        FETCH_3D();
        // Blocks to the nearest occupied one (occupancy.ts skipDistances): 0 in an occupied
        // block; at d ≥ 1 every block within d − 1 of this one is empty.
        float d = floor(texelFetch(uOccupancy, ivec3(block), 0).r * 255.0 + 0.5);
        // Where the ray leaves this block (occupied), or the cube of empty blocks around it.
        vec3 exitFace = block + farSide + (2.0 * farSide - 1.0) * max(d - 1.0, 0.0);
        vec3 tFace = (exitFace * blockSize - origin) * invDir;
        float tExit = min(min(tFace.x, tFace.y), tFace.z);
        if (d > 0.0) {
          // Leap to the first regular sample position past the exit, so a skipped render takes
          // exactly the samples of an unskipped one where anything is visible.
          i = max(i + 1, int(ceil((tExit - tNear) / uStepMm - offset)));
          continue;
        }
        // A sample at the exit itself may belong to the next block: it is looked up again
        // (taking a sample is always exact; only skipping one must be right). max: a ray that
        // grazes a block's corner leaves it no later than it is here.
        tBlockExit = max(tExit, t);
      }
#endif
      samplesTaken += 1.0;
      vec3 rgbSum = vec3(0.0);
      float wSum = 0.0;
#ifdef USE_MR_GRID
      vec4 texel = mrTexel(p);
#ifdef CH_MR
      fuse(rgbSum, wSum, texel[TEXEL_MR], ROW_MR);
#endif
#ifdef CH_LAA
      fuse(rgbSum, wSum, texel[TEXEL_LAA], ROW_LAA);
#endif
#ifdef CH_MYO
      fuse(rgbSum, wSum, texel[TEXEL_MYO], ROW_MYO);
#endif
#ifdef CH_RAV
      fuse(rgbSum, wSum, texel[TEXEL_RAV], ROW_RAV);
#endif
#endif
#ifdef CH_US
      vec3 q = usOrigin + usDir * t;
      fuse(rgbSum, wSum, usValue(q), ROW_US);
#endif
      float sampleAlpha = min(wSum, 1.0);
      // A transparent sample changes nothing: no colour, no gradient, no compositing.
      if (sampleAlpha > 0.0) {
        vec3 sampleRgb = rgbSum / wSum;
#ifdef USE_SHADING
        // Shade only samples at or above uShadeMinAlpha (1/255 by default: below it a sample cannot
        // change an 8-bit pixel by more than its own tiny weight); the gradient costs the fetches.
        if (sampleAlpha >= uShadeMinAlpha) {
#if defined(USE_MR_GRID) && defined(USE_GRADIENT_TEXTURE)
          vec3 diff = fetch(uGradTex, p).xyz - uGradOffset;
#elif defined(USE_MR_GRID) && defined(USE_FORWARD_GRADIENT)
          vec3 h = uGradStep;
#ifdef USE_TEMPORAL_INTERP
          float c0 = fetch(uMrGrid0, p)[TEXEL_MR]; // the gradient is phase k's
#else
          float c0 = texel[TEXEL_MR];
#endif
          vec3 diff = vec3(
            fetch(uMrGrid0, p + vec3(h.x, 0.0, 0.0))[TEXEL_MR] - c0,
            fetch(uMrGrid0, p + vec3(0.0, h.y, 0.0))[TEXEL_MR] - c0,
            fetch(uMrGrid0, p + vec3(0.0, 0.0, h.z))[TEXEL_MR] - c0);
#elif defined(USE_FORWARD_GRADIENT)
          vec3 h = uGradStep;
          float c0 = usValue(q);
          vec3 diff = vec3(
            usValue(q + vec3(h.x, 0.0, 0.0)) - c0,
            usValue(q + vec3(0.0, h.y, 0.0)) - c0,
            usValue(q + vec3(0.0, 0.0, h.z)) - c0);
#elif defined(USE_MR_GRID)
          vec3 h = uGradStep;
          vec3 diff = vec3(
            fetch(uMrGrid0, p + vec3(h.x, 0.0, 0.0))[TEXEL_MR] - fetch(uMrGrid0, p - vec3(h.x, 0.0, 0.0))[TEXEL_MR],
            fetch(uMrGrid0, p + vec3(0.0, h.y, 0.0))[TEXEL_MR] - fetch(uMrGrid0, p - vec3(0.0, h.y, 0.0))[TEXEL_MR],
            fetch(uMrGrid0, p + vec3(0.0, 0.0, h.z))[TEXEL_MR] - fetch(uMrGrid0, p - vec3(0.0, 0.0, h.z))[TEXEL_MR]);
#else
          vec3 h = uGradStep;
          vec3 diff = vec3(
            usValue(q + vec3(h.x, 0.0, 0.0)) - usValue(q - vec3(h.x, 0.0, 0.0)),
            usValue(q + vec3(0.0, h.y, 0.0)) - usValue(q - vec3(0.0, h.y, 0.0)),
            usValue(q + vec3(0.0, 0.0, h.z)) - usValue(q - vec3(0.0, 0.0, h.z)));
#endif
          sampleRgb = shade(sampleRgb, gradToWorld * diff, viewDir);
        }
#endif
#include <composite_fragment>
      }
      i++;
      if (accum.a >= uEarlyStop) break; // early ray termination
    }
  }
#ifdef USE_OCCLUDER
  // The volume in front of the device blends over it (the seed's Algorithm 1).
  if (!surfaceDone && accum.a < uEarlyStop) {
    accum.rgb += (1.0 - accum.a) * uOccOpacity * surfaceRgb;
    accum.a += (1.0 - accum.a) * uOccOpacity;
  }
#endif
#ifdef COUNT_FETCHES
  outColor = vec4(gFetches, gLutReads, samplesTaken, samplesInBox);
#else
  outColor = vec4(accum.rgb + (1.0 - accum.a) * uBackground, 1.0);
#endif
}
