// HatchLayer's stroke pass (nodes/hatch.py, _strokes): the pixels of the strokes it
// drops (too short, or nowhere surely selected by the occlusion) set back to no ink,
// one GL point (1 px, the default size) each, so the rest of the ink is never read
// back and written again.
#if defined VERTEX_SHADER
uniform vec2 u_size;
in vec2 a_pixel;                // framebuffer pixel, origin bottom left (its corner)
void main() {
    gl_Position = vec4((a_pixel + 0.5) / u_size * 2.0 - 1.0, 0.0, 1.0);
}
#endif

#if defined FRAGMENT_SHADER
layout(location = 0) out float f_ink;
void main() {
    f_ink = 0.0;
}
#endif
