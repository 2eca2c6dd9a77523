// The context in one pass (paper §3.4, Fig. 9): the ink layers (hatching) over the
// paper, then the cut faces of the cutting planes in paper colour (where the plane
// mask is non-zero), then the ink drawn on the cuts (stipples, contours).
#include "lib/fullscreen.glsl"

#ifndef BINARY
#define BINARY 0
#endif
#ifndef LAYERS
#define LAYERS 0
#endif
#ifndef CUT
#define CUT 0
#endif
#ifndef CUT_LAYERS
#define CUT_LAYERS 0
#endif
#ifndef SAME_SIZE
#define SAME_SIZE 0
#endif

#if defined FRAGMENT_SHADER
#if LAYERS > 0
uniform sampler2D t_ink[LAYERS];       // coverage, 1 = ink
#endif
#if CUT
uniform sampler2D t_cut;               // PlaneMask: 0 = no cut face
#endif
#if CUT_LAYERS > 0
uniform sampler2D t_cut_ink[CUT_LAYERS];
#endif
uniform vec3 u_ink;
uniform vec3 u_paper;
uniform vec2 u_size;
in vec2 v_uv;
layout(location = 0) out vec4 f_color;

float coverage(float a) {
#if BINARY
    return a >= 0.5 ? 1.0 : 0.0;   // print: pure black and white (paper §3.5)
#else
    return a;
#endif
}

// Layers of the output's own size are read texel for texel: a software rasteriser pays
// four fetches for a bilinear sample that lands on a texel centre anyway.
#if SAME_SIZE
#define INK(t) texelFetch(t, ivec2(gl_FragCoord.xy), 0).r
#else
#define INK(t) texture(t, uv).r
#endif

void main() {
    vec2 uv = gl_FragCoord.xy / u_size;
    vec3 color = u_paper;
#if LAYERS > 0
    for (int k = 0; k < LAYERS; ++k) color = mix(color, u_ink, coverage(INK(t_ink[k])));
#endif
#if CUT
    if (texelFetch(t_cut, ivec2(uv * vec2(textureSize(t_cut, 0))), 0).r > 0.5 / 255.0) color = u_paper;
#endif
#if CUT_LAYERS > 0
    for (int k = 0; k < CUT_LAYERS; ++k) color = mix(color, u_ink, coverage(INK(t_cut_ink[k])));
#endif
    f_color = vec4(color, 1.0);
}
#endif
