// Lines on the cut faces (paper Fig. 2(a), (b)): the contour between gray and white
// matter, centred on the boundary, and the outline of each cut face, inside it.
#include "lib/fullscreen.glsl"

#if defined FRAGMENT_SHADER
uniform sampler2D t_mask;        // PlaneMask labels: 255 white, gray ids, 0 no cut
uniform vec2 u_size;
uniform float u_contour_radius;  // half the contour width, framebuffer px
uniform float u_outline_radius;  // the outline width, framebuffer px
in vec2 v_uv;
layout(location = 0) out float f_ink;

const vec2 DIRS[8] = vec2[8](vec2(1, 0), vec2(0.70710678, 0.70710678), vec2(0, 1), vec2(-0.70710678, 0.70710678),
                             vec2(-1, 0), vec2(-0.70710678, -0.70710678), vec2(0, -1), vec2(0.70710678, -0.70710678));

float code_at(vec2 px) {
    ivec2 p = clamp(ivec2(px), ivec2(0), ivec2(u_size) - 1);   // the frame's edge is no boundary
    return floor(texelFetch(t_mask, p, 0).r * 255.0 + 0.5);
}

#ifndef CONTOUR
#define CONTOUR 1
#endif
#ifndef OUTLINE
#define OUTLINE 1
#endif

void main() {
    float c = code_at(gl_FragCoord.xy);
    if (c == 0.0) discard;   // no cut face here (most of the frame): the clear value, 0
    bool white = c == 255.0;
    bool ink = false;
    // straight-line taps (a software rasteriser runs every branch of a SIMD block)
    for (int s = 1; s <= 2; ++s) {
        for (int j = 0; j < 8; ++j) {
#if CONTOUR
            float q = code_at(gl_FragCoord.xy + DIRS[j] * u_contour_radius * float(s) * 0.5);
            ink = ink || (q != 0.0 && (q == 255.0) != white);
#endif
#if OUTLINE
            ink = ink || code_at(gl_FragCoord.xy + DIRS[j] * u_outline_radius * float(s) * 0.5) == 0.0;
#endif
        }
    }
    f_ink = ink ? 1.0 : 0.0;
}
#endif
