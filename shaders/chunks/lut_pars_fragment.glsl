// Lookup tables: 256 RGBA entries per channel, one layer of a 2D array texture per channel,
// linearly filtered within a layer only, so one channel's table never bleeds into another's.
// Blend and brightness factors per channel, in the same order. The rows (ROW_<ID>) and their
// count (NUM_LUT_ROWS) are defines from the channel table (app/shared/study/channels.ts).
uniform highp sampler2DArray uLut;
uniform float uBlend[NUM_LUT_ROWS];
uniform float uBrightness[NUM_LUT_ROWS];

vec4 classify(float value, int row) {
  LUT_READ();
  return texture(uLut, vec3((value * 255.0 + 0.5) / 256.0, 0.5, float(row)));
}

// Fusion of the channels at one sample (the seed paper's Eq. 1 in this form): each channel c
// contributes opacity w_c = blend_c · alpha_c and colour brightness_c · rgb_c; the sample's
// opacity is min(1, Σ w_c) and its colour the w-weighted mean.
void fuse(inout vec3 rgbSum, inout float wSum, float value, int row) {
  vec4 c = classify(value, row);
  float w = uBlend[row] * c.a;
  rgbSum += w * uBrightness[row] * c.rgb;
  wSum += w;
}
