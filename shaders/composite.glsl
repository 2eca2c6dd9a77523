// Ink layers laid over the paper in one pass: each layer's coverage mixes its ink in.
#include "lib/fullscreen.glsl"

#ifndef BINARY
#define BINARY 0
#endif
#ifndef LAYERS
#define LAYERS 1
#endif

#if defined FRAGMENT_SHADER
uniform sampler2D t_ink[LAYERS];   // coverage, 1 = ink
uniform vec3 u_ink;
uniform vec3 u_paper;
uniform vec2 u_size;
in vec2 v_uv;
layout(location = 0) out vec4 f_color;
void main() {
    vec2 uv = gl_FragCoord.xy / u_size;
    vec3 color = u_paper;
    for (int k = 0; k < LAYERS; ++k) {
        float a = texture(t_ink[k], uv).r;
#if BINARY
        a = a >= 0.5 ? 1.0 : 0.0;   // print: pure black and white (paper §3.5)
#endif
        color = mix(color, u_ink, a);
    }
    f_color = vec4(color, 1.0);
}
#endif
