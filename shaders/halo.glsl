// The halo around fibers in the context (paper §3.4): for every pixel, the fraction
// of a 5x5 sampling grid, spanning the halo width, that falls on fibers (core or halo).
#include "lib/fullscreen.glsl"

#if defined FRAGMENT_SHADER
uniform sampler2D t_fibers;   // g: covered by a fiber
uniform vec2 u_size;
uniform float u_extent;       // half the grid's extent, framebuffer px
in vec2 v_uv;
layout(location = 0) out float f_halo;
void main() {
    float hits = 0.0;
    for (int y = -2; y <= 2; ++y)
        for (int x = -2; x <= 2; ++x) {
            vec2 p = gl_FragCoord.xy + vec2(x, y) * (u_extent * 0.5);
            hits += texture(t_fibers, p / u_size).g > 0.5 ? 1.0 : 0.0;
        }
    f_halo = hits / 25.0;
}
#endif
