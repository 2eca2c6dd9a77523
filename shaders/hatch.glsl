// Slice-based hatching (paper §3.2.2) guided by ambient occlusion (§3.2.3).
// For each layer with plane normal N: d_p = P.N, the lower plane d_c = d_p - mod(d_p, d),
// and the pixel is inked when a neighbour at the line-width radius lies below d_c.
// All layers (cross-hatching) are computed in this one pass.
#include "lib/fullscreen.glsl"

#if defined FRAGMENT_SHADER
uniform sampler2D t_position;   // xyz world, w object id (linear filtering on)
uniform sampler2D t_ao;         // 1 = lit
uniform vec2 u_size;
uniform float u_spacing;        // d, mm
uniform float u_offset;         // phase of the planes, mm
uniform float u_radius;         // neighbourhood radius (line width), framebuffer px
uniform vec3 u_normals[4];
uniform int u_layers;
uniform bool u_ao_guided;
uniform float u_lit;
uniform float u_step;
uniform float u_dark;
uniform float u_dark_gain;
uniform uint u_objects[8];      // 256-bit mask of object ids to hatch
in vec2 v_uv;
layout(location = 0) out float f_ink;

// 8 directions; the radius is divided by the mean reach of 8 taps, (8/pi) sin(pi/8),
// so that the drawn width equals u_radius on average over line angles.
const vec2 DIRS[8] = vec2[8](vec2(1, 0), vec2(0.70710678, 0.70710678), vec2(0, 1), vec2(-0.70710678, 0.70710678),
                             vec2(-1, 0), vec2(-0.70710678, -0.70710678), vec2(0, -1), vec2(0.70710678, -0.70710678));
const float REACH = 0.97449536;

bool selected(int id) {
    return ((u_objects[id >> 5] >> uint(id & 31)) & 1u) != 0u;
}

void main() {
    ivec2 px = ivec2(gl_FragCoord.xy);
    vec4 c = texelFetch(t_position, px, 0);
    int id = int(c.w + 0.5);
    f_ink = 0.0;
    if (id == 0 || !selected(id)) return;
    float ao = u_ao_guided ? texture(t_ao, gl_FragCoord.xy / u_size).r : 0.0;
    float widen = 1.0;
    if (u_ao_guided && u_dark > 0.0) {
        float t = clamp((u_dark - ao) / u_dark, 0.0, 1.0);
        widen = 1.0 + u_dark_gain * t * t;     // very dark regions: lines grow until they merge
    }
    float r = u_radius / REACH * widen;
    for (int k = 0; k < u_layers; ++k) {
        if (u_ao_guided && ao >= u_lit - float(k) * u_step) continue;
        vec3 n = u_normals[k];
        float band = floor((dot(c.xyz, n) + u_offset) / u_spacing);
        for (int j = 0; j < 8; ++j) {
            vec4 q = texture(t_position, (gl_FragCoord.xy + DIRS[j] * r) / u_size);
            if (abs(q.w - c.w) > 0.01) continue;   // another object or the background
            if (floor((dot(q.xyz, n) + u_offset) / u_spacing) < band) { f_ink = 1.0; return; }
        }
    }
}
#endif
