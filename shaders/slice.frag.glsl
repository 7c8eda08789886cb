// A 2D slice through the resident volumes (the same textures the raycaster samples: nothing is
// uploaded for it): MR or ultrasound at the phase on screen, windowed, the soft masks drawn as
// their ½ iso-lines. Which component of the MR grid's texel is which mask comes in as a selector
// (uMaskPick, from the channel table), never as a constant here.
precision highp float;
precision highp sampler3D;

uniform sampler3D uMr0;
uniform sampler3D uMr1;
uniform float uFrac;
uniform sampler3D uUs0;
uniform sampler3D uUs1;
uniform float uUsFrac;
uniform mat4 uWorldToTex;
uniform mat4 uWorldToUsTex;
uniform vec3 uOrigin; // world point at the pane's centre
uniform vec3 uRight;  // world vector from the centre to the right edge
uniform vec3 uUp;     // world vector from the centre to the top edge
uniform vec2 uPixel;  // one pixel in uv
uniform float uWindow;
uniform float uLevel;
uniform int uSource;  // 0: MR, 1: ultrasound
uniform vec4 uMaskPick[3];
uniform vec3 uMaskColor[3];
uniform float uMaskOn[3];

in vec2 vUv;
out vec4 fragColor;

vec3 worldAt(vec2 uv) {
  vec2 s = uv * 2.0 - 1.0;
  return uOrigin + s.x * uRight + s.y * uUp;
}
bool inUnitBox(vec3 t) {
  return all(greaterThanEqual(t, vec3(0.0))) && all(lessThanEqual(t, vec3(1.0)));
}
vec4 mrTexel(vec3 w) {
  vec3 t = (uWorldToTex * vec4(w, 1.0)).xyz;
  if (!inUnitBox(t)) return vec4(-1.0);
  return mix(texture(uMr0, t), texture(uMr1, t), uFrac);
}

void main() {
  vec3 w = worldAt(vUv);
  float v;
  bool inside;
  if (uSource == 1) {
    vec3 t = (uWorldToUsTex * vec4(w, 1.0)).xyz;
    inside = inUnitBox(t);
    v = inside ? mix(texture(uUs0, t).r, texture(uUs1, t).r, uUsFrac) : 0.0;
  } else {
    vec4 m = mrTexel(w);
    inside = m.x >= 0.0;
    v = max(m.x, 0.0);
  }
  float g = clamp((v - (uLevel - 0.5 * uWindow)) / max(uWindow, 1e-4), 0.0, 1.0);
  vec3 colour = inside ? vec3(g) : vec3(0.06, 0.07, 0.09);
  // Mask outlines: a pixel inside a mask (≥ ½) with a neighbour outside it.
  vec4 c = mrTexel(w);
  if (c.x >= 0.0) {
    vec4 n0 = mrTexel(worldAt(vUv + vec2(uPixel.x, 0.0)));
    vec4 n1 = mrTexel(worldAt(vUv - vec2(uPixel.x, 0.0)));
    vec4 n2 = mrTexel(worldAt(vUv + vec2(0.0, uPixel.y)));
    vec4 n3 = mrTexel(worldAt(vUv - vec2(0.0, uPixel.y)));
    for (int i = 0; i < 3; i++) {
      if (uMaskOn[i] < 0.5) continue;
      float here = dot(c, uMaskPick[i]);
      float lo = min(min(dot(n0, uMaskPick[i]), dot(n1, uMaskPick[i])),
                     min(dot(n2, uMaskPick[i]), dot(n3, uMaskPick[i])));
      if (here >= 0.5 && lo < 0.5) colour = uMaskColor[i];
    }
  }
  fragColor = vec4(colour, 1.0);
}
