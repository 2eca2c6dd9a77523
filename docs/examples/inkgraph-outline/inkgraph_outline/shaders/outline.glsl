// Outline: silhouettes (object, background or depth changes) and creases (normal changes).
#include "lib/fullscreen.glsl"

#if defined FRAGMENT_SHADER
uniform sampler2D t_position;   // w: object id
uniform sampler2D t_normal;     // xyz: normal, w: eye depth
uniform float u_radius;
uniform float u_cos_crease;
uniform float u_depth_jump;
in vec2 v_uv;
layout(location = 0) out float f_ink;
void main() {
    ivec2 px = ivec2(gl_FragCoord.xy);
    ivec2 hi = textureSize(t_position, 0) - 1;
    float id = texelFetch(t_position, px, 0).w;
    vec4 n = texelFetch(t_normal, px, 0);
    f_ink = 0.0;
    if (id < 0.5) return;
    int r = max(1, int(round(u_radius)));
    for (int y = -r; y <= r; ++y)
        for (int x = -r; x <= r; ++x) {
            if (x * x + y * y > r * r) continue;
            ivec2 q = clamp(px + ivec2(x, y), ivec2(0), hi);
            float qid = texelFetch(t_position, q, 0).w;
            vec4 qn = texelFetch(t_normal, q, 0);
            bool silhouette = qid != id || qn.w > n.w * (1.0 + u_depth_jump);
            bool crease = dot(qn.xyz, n.xyz) < u_cos_crease;
            if (silhouette || crease) { f_ink = 1.0; return; }
        }
}
#endif
