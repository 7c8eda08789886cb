// Volume proxy: the unit texture-space box, placed in the world by modelMatrix (= texToWorld).
out vec3 vWorldPos;

void main() {
  vec4 world = modelMatrix * vec4(position, 1.0);
  vWorldPos = world.xyz;
  gl_Position = projectionMatrix * viewMatrix * world;
}
