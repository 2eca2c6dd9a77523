// Supersampling resolve on the GPU: each output pixel is the box average of its
// FACTOR x FACTOR framebuffer pixels, so only the output-size image is read back.
#include "lib/fullscreen.glsl"

#ifndef FACTOR
#define FACTOR 2
#endif

#if defined FRAGMENT_SHADER
uniform sampler2D t_image;
in vec2 v_uv;
layout(location = 0) out vec4 f_color;
void main() {
    ivec2 base = ivec2(gl_FragCoord.xy) * FACTOR;
    vec4 sum = vec4(0.0);
    for (int y = 0; y < FACTOR; ++y)
        for (int x = 0; x < FACTOR; ++x) sum += texelFetch(t_image, base + ivec2(x, y), 0);
    f_color = sum / float(FACTOR * FACTOR);
}
#endif
