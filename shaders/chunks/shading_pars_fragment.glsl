#ifdef USE_SHADING
// Phong with a headlight; normals from central differences of the shading channel, converted
// from texture to world space by the transpose of the world→texture Jacobian (chain rule), so
// anisotropic and oblique voxels shade with their true geometry.
uniform vec4 uPhong; // ambient, diffuse, specular, shininess
uniform vec3 uGradStep; // one voxel in texture units
uniform float uShadeMinAlpha; // samples below this opacity are not shaded (no gradient fetched)

// g: the world gradient, transpose(J) · the texture-space gradient (the caller folds transpose(J)
// and the differences' spacing into one matrix per pixel).
vec3 shade(vec3 color, vec3 g, vec3 viewDir) {
  float len2 = dot(g, g);
  if (!(len2 > 1e-16)) return color * (uPhong.x + uPhong.y); // flat region: lit as facing the light
  float ndl = abs(dot(g, viewDir)) * inversesqrt(len2); // |n · v|: two-sided, light at the eye
  float spec = pow(max(2.0 * ndl * ndl - 1.0, 0.0), uPhong.w);
  return color * (uPhong.x + uPhong.y * ndl) + uPhong.z * spec;
}
#endif
