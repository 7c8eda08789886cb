#ifdef USE_SHADING
// Phong with a headlight; normals from central differences of the shading channel, converted
// from texture to world space by the transpose of the world→texture Jacobian (chain rule), so
// anisotropic and oblique voxels shade with their true geometry.
uniform vec4 uPhong; // ambient, diffuse, specular, shininess
uniform vec3 uGradStep; // one voxel in texture units
uniform float uShadeMinAlpha; // samples below this opacity are not shaded (no gradient fetched)

vec3 shade(vec3 color, vec3 gradTex, vec3 viewDir) {
  vec3 g = transpose(mat3(SHADE_WORLD_TO_TEX)) * gradTex;
  float len = length(g);
  if (!(len > 1e-8)) return color * (uPhong.x + uPhong.y); // flat region: lit as facing the light
  vec3 n = g / len;
  float ndl = abs(dot(n, viewDir)); // two-sided, light at the eye
  float spec = pow(max(2.0 * ndl * ndl - 1.0, 0.0), uPhong.w);
  return color * (uPhong.x + uPhong.y * ndl) + uPhong.z * spec;
}
#endif
