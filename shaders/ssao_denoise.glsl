// Removes SSAO's 4x4 rotation pattern: a depth-aware 4x4 box average (similar depth), so
// hatching gated by the occlusion is not broken into dashes.  The raw pass stores its eye
// depth next to the accessibility, so the box is four textureGathers of each (a software
// rasteriser fetches a 2x2 gather for about the price of one texel).
#include "lib/fullscreen.glsl"

#if defined FRAGMENT_SHADER
uniform sampler2D t_ao;         // r: accessibility, g: eye depth (0 on the background); clamped to edge
uniform vec2 u_size;            // AO target size
uniform float u_depth_tolerance;
in vec2 v_uv;
layout(location = 0) out float f_ao;
void main() {
    ivec2 px = ivec2(gl_FragCoord.xy);
    vec2 centre = texelFetch(t_ao, px, 0).rg;
    if (centre.g <= 0.0) { f_ao = 1.0; return; }
    float sum = 0.0, n = 0.0;
    // gathers at the shared corners of the 2x2 blocks cover texels -2..1 around px
    for (int k = 0; k < 4; ++k) {
        vec2 uv = (vec2(px) + vec2(k & 1, k >> 1) * 2.0 - 1.0 + 0.0) / u_size;
        vec4 a = textureGather(t_ao, uv, 0);
        vec4 z = textureGather(t_ao, uv, 1);
        vec4 w = vec4(lessThanEqual(abs(z - centre.g), vec4(u_depth_tolerance)));   // background too
        sum += dot(a, w);
        n += dot(w, vec4(1.0));
    }
    f_ao = n > 0.0 ? sum / n : centre.r;
}
#endif
