// Slice-based hatching (paper §3.2.2) guided by ambient occlusion (§3.2.3).
// For each layer with cutting-surface normal N: d_p = P.N (or a rounded variant),
// the lower plane d_c = d_p - mod(d_p, d), and the pixel is inked when a neighbour at
// the line-width radius lies below d_c.  All layers (cross-hatching) in one pass.
//
// Zoom: the paper adjusts d continuously.  Here d steps through powers of two (mm) and
// the half-spacing family is blended in by growing its width from 0 as one zooms in,
// the "ideal" the paper describes: lines stay where they are on the surface and new
// ones are added between them, while the tone on screen stays constant.
#include "lib/fullscreen.glsl"

#if defined FRAGMENT_SHADER
#include "lib/noise.glsl"
uniform sampler2D t_position;   // xyz world, w object id (linear filtering on)
uniform sampler2D t_ao;         // 1 = lit
uniform vec2 u_size;
uniform float u_spacing;        // d, mm (the coarse family)
uniform float u_blend;          // width factor of the half-spacing family, 0..1 (-1: none)
uniform float u_offset;         // phase of the planes, mm
uniform float u_radius;         // neighbourhood radius (line width), framebuffer px
uniform vec3 u_normals[4];
uniform int u_layers;
uniform int u_surface;          // 0 planes, 1 folded |P - C|.N (paper), 2 cylinders, 3 spheres
uniform vec3 u_center;
uniform float u_wobble;         // fraction of the spacing
uniform float u_wobble_scale;   // mm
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

float distance_to_origin(vec3 p, vec3 n) {
    vec3 q = p - u_center;
    float d;
    if (u_surface == 1) d = dot(abs(q), n);
    else if (u_surface == 2) d = length(q - dot(q, n) * n);
    else if (u_surface == 3) d = length(q);
    else d = dot(p, n);
    if (u_wobble > 0.0) d += u_wobble * u_spacing * ink_noise(p / u_wobble_scale);
    return d + u_offset;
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
    // with blending, planes lie every d/2: even ones are the coarse family, odd ones new
    float unit = u_blend >= 0.0 ? 0.5 * u_spacing : u_spacing;
    for (int k = 0; k < u_layers; ++k) {
        if (u_ao_guided && ao >= u_lit - float(k) * u_step) continue;
        vec3 n = u_normals[k];
        float band = floor(distance_to_origin(c.xyz, n) / unit);
        bool coarse = u_blend < 0.0 || mod(band, 2.0) == 0.0;
        float r = u_radius / REACH * widen * (coarse ? 1.0 : u_blend);
        if (r <= 0.0) continue;
        for (int j = 0; j < 8; ++j) {
            vec4 q = texture(t_position, (gl_FragCoord.xy + DIRS[j] * r) / u_size);
            if (abs(q.w - c.w) > 0.01) continue;   // another object or the background
            if (floor(distance_to_origin(q.xyz, n) / unit) < band) { f_ink = 1.0; return; }
        }
    }
}
#endif
