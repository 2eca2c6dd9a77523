// G-buffer pass (paper §3.2.2): world positions as 32-bit floats, normals, depth, object id.
#include "lib/camera.glsl"

#if defined VERTEX_SHADER
uniform vec4 u_clip[6];      // cutting planes (n, d): removed where dot(n, x) > d (paper §3.3)
uniform int u_clip_count;
in vec3 a_position;
in vec3 a_normal;
out vec3 v_world;
out vec3 v_normal;
out float v_eye_depth;
out float gl_ClipDistance[6];
void main() {
    for (int i = 0; i < 6; ++i)
        gl_ClipDistance[i] = i < u_clip_count ? u_clip[i].w - dot(u_clip[i].xyz, a_position) : 1.0;
    vec4 eye = u_view * vec4(a_position, 1.0);
    v_world = a_position;
    v_normal = a_normal;
    v_eye_depth = -eye.z;
    gl_Position = u_proj * eye;
}
#endif

#if defined FRAGMENT_SHADER
uniform float u_object_id;
uniform vec3 u_eye;          // camera position, world
uniform vec3 u_view_dir;     // viewing direction, world (orthographic)
uniform bool u_orthographic;
in vec3 v_world;
in vec3 v_normal;
in float v_eye_depth;
layout(location = 0) out vec4 f_position;
layout(location = 1) out vec4 f_normal;
void main() {
    vec3 n = normalize(v_normal);
    vec3 to_eye = u_orthographic ? -u_view_dir : normalize(u_eye - v_world);
    // two-sided: the normal always faces the viewer, so inner walls of a cut shade too
    if (dot(n, to_eye) < 0.0) n = -n;
    f_position = vec4(v_world, u_object_id);
    f_normal = vec4(n, v_eye_depth);
}
#endif
