// A slice pane: one full-screen quad; the fragment shader maps its uv onto the slice plane.
out vec2 vUv;
void main() {
  vUv = uv;
  gl_Position = vec4(position.xy, 0.0, 1.0);
}
