precision highp float;
precision highp sampler3D;

#include <ray_pars_fragment>
#include <lut_pars_fragment>

uniform sampler3D uVolume;

in vec3 vWorldPos;
out vec4 outColor;

void main() {
  vec3 dirWorld = normalize(vWorldPos - cameraPosition);
  vec3 origin = (uWorldToTex * vec4(cameraPosition, 1.0)).xyz;
  vec3 dir = mat3(uWorldToTex) * dirWorld; // texture units per world millimetre
  vec2 span = intersectUnitBox(origin, dir);
  float tNear = max(span.x, 0.0);
  float tFar = span.y;
  vec4 accum = vec4(0.0);
  if (tNear < tFar) {
    for (int i = 0; i < uMaxSteps; i++) {
      float t = tNear + (float(i) + 0.5) * uStepMm;
      if (t >= tFar) break;
      float value = texture(uVolume, origin + dir * t).r;
      vec4 sampleColor = classify(value, 0.0, 1.0);
      sampleColor.rgb *= uBrightness;
#include <composite_fragment>
      if (accum.a >= 0.99) break; // early ray termination
    }
  }
  outColor = vec4(accum.rgb + (1.0 - accum.a) * uBackground, 1.0);
}
