// Print (paper §3.5): pure black and white at the output size.  Each block of
// FACTOR x FACTOR framebuffer pixels, one output pixel once the supersampling is
// resolved, becomes all ink or all paper by its mean gray level (ink below half, as
// the print threshold after a resolve decides), so the resolved figure holds no gray:
// a line the halo thins below half an output pixel is shortened, never grayed.
#include "lib/fullscreen.glsl"

#ifndef FACTOR
#define FACTOR 2
#endif

#if defined FRAGMENT_SHADER
uniform sampler2D t_image;   // the composed figure, framebuffer pixels
uniform vec3 u_ink;
uniform vec3 u_paper;
in vec2 v_uv;
layout(location = 0) out vec4 f_color;
const vec3 LUMA = vec3(0.299, 0.587, 0.114);   // Rec. 601, as the output stage's threshold
void main() {
    // blocks start at multiples of FACTOR: tiles start there too, so a tiled figure agrees
    ivec2 base = ivec2(gl_FragCoord.xy) / FACTOR * FACTOR;
    ivec2 last = textureSize(t_image, 0) - 1;
    float gray = 0.0;
    for (int y = 0; y < FACTOR; ++y)
        for (int x = 0; x < FACTOR; ++x) gray += dot(texelFetch(t_image, min(base + ivec2(x, y), last), 0).rgb, LUMA);
    f_color = vec4(gray < 0.5 * float(FACTOR * FACTOR) ? u_ink : u_paper, 1.0);
}
#endif
