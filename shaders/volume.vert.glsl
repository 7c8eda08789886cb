// Volume proxy: the unit texture-space box, placed in the world by modelMatrix (= texToWorld).
// It only decides which pixels run the fragment shader, which forms each pixel's ray itself.
void main() {
  gl_Position = projectionMatrix * viewMatrix * modelMatrix * vec4(position, 1.0);
}
