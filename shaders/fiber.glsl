// Fiber tracts with depth-dependent halos [Everts et al. 2009], paper §3.1/§3.4.
// Every segment of every streamline is a view-aligned strip built here from the
// points buffer (vertex pulling: no geometry shader, no per-frame CPU work).  The
// strip's core is ink; the rest is a white halo whose depth is pushed back with the
// distance from the core, so a line cuts a gap into lines clearly behind it but not
// into lines at about its own depth: dense bundles stay dark and merge.
#include "lib/camera.glsl"

#if defined VERTEX_SHADER
layout(std430, binding = 0) readonly buffer Points { float pts[]; };     // xyz, tightly packed
layout(std430, binding = 1) readonly buffer Segments { uint seg[]; };    // first point of each segment
uniform float u_width;        // full strip width, framebuffer px
uniform float u_near;
uniform float u_far;
uniform float u_depth_cue;    // width factor lost at the far end of the scene
out float v_side;
out float v_eye_depth;

vec3 point(uint i) { return vec3(pts[3u * i], pts[3u * i + 1u], pts[3u * i + 2u]); }

#ifndef INSTANCED
#define INSTANCED 0
#endif
void main() {
#if INSTANCED
    uint i0 = seg[gl_InstanceID];
    int corner = gl_VertexID;
#else
    // one draw of six vertices a segment (two triangles): a software rasteriser shades
    // vertices eight at a time, and an instance of four would leave half the lanes idle
    uint i0 = seg[gl_VertexID / 6];
    const int CORNERS[6] = int[6](0, 1, 2, 2, 1, 3);
    int corner = CORNERS[gl_VertexID % 6];
#endif
    vec4 ea = u_view * vec4(point(i0), 1.0);
    vec4 eb = u_view * vec4(point(i0 + 1u), 1.0);
    bool at_b = (corner & 1) == 1;
    float side = (corner & 2) == 2 ? 1.0 : -1.0;
    vec4 ca = u_proj * ea, cb = u_proj * eb;
    vec2 half_size = 0.5 * u_size;
    vec2 d = cb.xy / cb.w * half_size - ca.xy / ca.w * half_size;
    float len = length(d);
    d = len > 1e-6 ? d / len : vec2(1.0, 0.0);
    vec2 n = vec2(-d.y, d.x);
    vec4 e = at_b ? eb : ea;
    vec4 c = at_b ? cb : ca;
    float depth = -e.z;
    float cue = 1.0 - u_depth_cue * clamp((depth - u_near) / max(u_far - u_near, 1e-6), 0.0, 1.0);
    float hw = 0.5 * u_width * cue;
    // widen across the line, and reach half a width past each end so joints close
    vec2 offset = n * side * hw + d * (at_b ? 0.5 : -0.5) * hw;
    c.xy += offset / half_size * c.w;
    gl_Position = c;
    v_side = side;
    v_eye_depth = depth;
}
#endif

#if defined FRAGMENT_SHADER
uniform float u_core;         // fraction of the width that is ink
uniform float u_halo_depth;   // mm the halo's edge is pushed back
in float v_side;
in float v_eye_depth;
layout(location = 0) out vec4 f_fiber;   // r: ink, g: covered (core or halo)
layout(location = 1) out float f_depth;  // eye depth of the line, mm
// the halo only ever pushes depth back: with a LESS test the rasteriser may reject a
// fragment on its interpolated depth before shading it (conservative depth, GL 4.2)
layout(depth_greater) out float gl_FragDepth;
void main() {
    float s = abs(v_side);
    bool core = s <= u_core;
    float push = core ? 0.0 : (s - u_core) / max(1.0 - u_core, 1e-6) * u_halo_depth;
    // the projection of the point (0, 0, -(depth + push)) in eye space: its z and w only
    float z = -(v_eye_depth + push);
    vec2 zw = vec2(u_proj[2][2], u_proj[2][3]) * z + vec2(u_proj[3][2], u_proj[3][3]);
    gl_FragDepth = clamp(zw.x / zw.y * 0.5 + 0.5, 0.0, 1.0);
    f_fiber = vec4(core ? 1.0 : 0.0, 1.0, 0.0, 1.0);
    f_depth = v_eye_depth;
}
#endif
