// Removes SSAO's 4x4 rotation pattern: a depth-aware 4x4 box average (similar depth), so hatching gated by the occlusion is not broken into dashes.
#include "lib/fullscreen.glsl"

#if defined FRAGMENT_SHADER
uniform sampler2D t_ao;
uniform sampler2D t_normal;     // w: eye depth, 0 on the background
uniform vec2 u_size;            // AO target size
uniform vec2 u_gsize;           // G-buffer size
uniform float u_depth_tolerance;
in vec2 v_uv;
layout(location = 0) out float f_ao;
void main() {
    ivec2 px = ivec2(gl_FragCoord.xy);
    ivec2 aosize = ivec2(u_size);
    vec2 scale = u_gsize / u_size;
    ivec2 gp = ivec2(vec2(px) * scale);
    float z = texelFetch(t_normal, gp, 0).w;
    if (z <= 0.0) { f_ao = 1.0; return; }
    float sum = 0.0, n = 0.0;
    for (int y = -2; y < 2; ++y)
        for (int x = -2; x < 2; ++x) {
            ivec2 q = clamp(px + ivec2(x, y), ivec2(0), aosize - 1);
            ivec2 gq = ivec2(vec2(q) * scale);
            if (abs(texelFetch(t_normal, gq, 0).w - z) > u_depth_tolerance) continue;  // background too
            sum += texelFetch(t_ao, q, 0).r;
            n += 1.0;
        }
    f_ao = n > 0.0 ? sum / n : texelFetch(t_ao, px, 0).r;
}
#endif
