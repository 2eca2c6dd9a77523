// Lay one ink layer over the picture: ink colour where the mask says, paper elsewhere.
#include "lib/fullscreen.glsl"

#ifndef BINARY
#define BINARY 0
#endif

#if defined FRAGMENT_SHADER
uniform sampler2D t_ink;     // coverage, 1 = ink
uniform vec3 u_ink;
uniform vec2 u_size;
in vec2 v_uv;
layout(location = 0) out vec4 f_color;
void main() {
    float a = texture(t_ink, gl_FragCoord.xy / u_size).r;
#if BINARY
    a = a >= 0.5 ? 1.0 : 0.0;   // print: pure black and white (paper §3.5)
#endif
    f_color = vec4(u_ink, a);    // blended over the paper with (SRC_ALPHA, ONE_MINUS_SRC_ALPHA)
}
#endif
