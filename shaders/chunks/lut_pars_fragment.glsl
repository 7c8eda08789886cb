// Lookup table: 256 RGBA entries per channel, one row per channel, linearly filtered.
uniform sampler2D uLut;
uniform float uBrightness;

vec4 classify(float value, float row, float rows) {
  return texture(uLut, vec2((value * 255.0 + 0.5) / 256.0, (row + 0.5) / rows));
}
