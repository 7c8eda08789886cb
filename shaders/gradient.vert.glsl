// A full-viewport triangle pair for the gradient pass (positions already in clip space).
void main() {
  gl_Position = vec4(position.xy, 0.0, 1.0);
}
