// Marching cubes in a compute shader (paper §3.2.1 extracts on the GPU [Tatarchuk et
// al. 2007] and keeps the result until the threshold changes; here the output goes to
// a buffer that the executor caches).  Pass 0 counts triangles, pass 1 writes them:
// each cell reserves its slots with an atomic add, so the buffer is sized exactly.
#if defined COMPUTE_SHADER
layout(local_size_x = 4, local_size_y = 4, local_size_z = 4) in;

uniform sampler3D t_volume;      // voxel values (R32F), texelFetch only
uniform ivec3 u_cells;           // voxel dims - 1
uniform float u_iso;
uniform mat4 u_affine;           // voxel -> world mm
uniform mat3 u_normal_matrix;    // inverse transpose of the affine's linear part
uniform int u_pass;              // 0: count, 1: emit

layout(std430, binding = 0) readonly buffer TriTable { int tri_table[]; };   // 256 x 16
layout(std430, binding = 1) buffer Counter { uint triangles; };
layout(std430, binding = 2) writeonly buffer Vertices { float vertices[]; }; // 6 floats a vertex

const ivec3 CORNER[8] = ivec3[8](ivec3(0, 0, 0), ivec3(1, 0, 0), ivec3(1, 1, 0), ivec3(0, 1, 0),
                                 ivec3(0, 0, 1), ivec3(1, 0, 1), ivec3(1, 1, 1), ivec3(0, 1, 1));
const ivec2 EDGE[12] = ivec2[12](ivec2(0, 1), ivec2(1, 2), ivec2(2, 3), ivec2(3, 0), ivec2(4, 5), ivec2(5, 6),
                                 ivec2(6, 7), ivec2(7, 4), ivec2(0, 4), ivec2(1, 5), ivec2(2, 6), ivec2(3, 7));

float value(ivec3 p) {
    return texelFetch(t_volume, clamp(p, ivec3(0), u_cells), 0).r;
}

vec3 gradient(ivec3 p) {
    return vec3(value(p + ivec3(1, 0, 0)) - value(p - ivec3(1, 0, 0)),
                value(p + ivec3(0, 1, 0)) - value(p - ivec3(0, 1, 0)),
                value(p + ivec3(0, 0, 1)) - value(p - ivec3(0, 0, 1)));
}

void main() {
    ivec3 cell = ivec3(gl_GlobalInvocationID);
    if (any(greaterThanEqual(cell, u_cells))) return;
    float v[8];
    int cube = 0;
    for (int i = 0; i < 8; ++i) {
        v[i] = value(cell + CORNER[i]);
        if (v[i] > u_iso) cube |= 1 << i;
    }
    if (cube == 0 || cube == 255) return;
    int n = 0;
    while (n < 15 && tri_table[cube * 16 + n] >= 0) n += 3;
    if (n == 0) return;
    uint base = atomicAdd(triangles, uint(n / 3));
    if (u_pass == 0) return;
    for (int k = 0; k < n; ++k) {
        ivec2 e = EDGE[tri_table[cube * 16 + k]];
        float a = v[e.x], b = v[e.y];
        float t = clamp((u_iso - a) / (b - a), 0.0, 1.0);
        ivec3 pa = cell + CORNER[e.x], pb = cell + CORNER[e.y];
        vec3 p = mix(vec3(pa), vec3(pb), t);
        // normals point towards lower values (outwards for a bright object)
        vec3 g = -mix(gradient(pa), gradient(pb), t);
        vec3 nw = u_normal_matrix * g;
        float len = length(nw);
        nw = len > 0.0 ? nw / len : vec3(0.0, 0.0, 1.0);
        vec3 w = (u_affine * vec4(p, 1.0)).xyz;
        uint o = (base * 3u + uint(k)) * 6u;
        vertices[o + 0u] = w.x; vertices[o + 1u] = w.y; vertices[o + 2u] = w.z;
        vertices[o + 3u] = nw.x; vertices[o + 4u] = nw.y; vertices[o + 5u] = nw.z;
    }
}
#endif
