// Cutting-plane mask (paper §3.3, steps 1 and 2; the mask of §3.4, Fig. 9(b)).
// Each plane is drawn as its cross-section of the volume grid; a fragment is kept where
// the volume is inside the iso-surface (value above the threshold), where no other
// plane has cut it away and where no surface of the G-buffer lies in front.  It is
// labelled white, or with its plane's gray id where the segmentation says gray matter.
#include "lib/camera.glsl"

#if defined VERTEX_SHADER
in vec3 a_position;
out vec3 v_world;
out float v_eye_depth;
void main() {
    vec4 eye = u_view * vec4(a_position, 1.0);
    v_world = a_position;
    v_eye_depth = -eye.z;
    gl_Position = u_proj * eye;
}
#endif

#if defined FRAGMENT_SHADER
uniform sampler3D t_volume;
uniform mat4 u_volume_from_world;       // world mm -> voxel index
uniform vec3 u_volume_shape;
uniform float u_threshold;
uniform bool u_has_segmentation;
uniform sampler3D t_segmentation;
uniform mat4 u_segmentation_from_world;
uniform vec3 u_segmentation_shape;
uniform float u_gray_threshold;
uniform int u_label_count;               // > 0: a label volume, these labels are gray
uniform float u_labels[16];
// Where this plane keeps one index coordinate of a grid fixed (an axis-aligned cut, as in
// every preset), its section of that grid was resampled once into a 2D texture (the
// plane does not move with the camera): a bilinear lookup there gives what the 3D
// texture's trilinear lookup gives on the plane, at half the texels.
uniform bool u_volume_sliced;
uniform sampler2D t_volume_slice;        // texel (x, y) = index (ijk[axes.x], ijk[axes.y])
uniform ivec2 u_volume_axes;             // the two index axes the section spans
uniform bool u_segmentation_sliced;
uniform sampler2D t_segmentation_slice;
uniform ivec2 u_segmentation_axes;
uniform bool u_has_gbuffer;
uniform sampler2D t_position;            // xyz world, w object id (0 = background)
uniform vec4 u_planes[6];                // (n, d): removed where dot(n, x) > d
uniform int u_plane_count;
uniform int u_plane;
uniform float u_gray_code;               // this plane's gray id / 255
in vec3 v_world;
in float v_eye_depth;
layout(location = 0) out float f_code;

bool in_grid(vec3 ijk, vec3 shape) {
    return all(greaterThanEqual(ijk, vec3(-0.5))) && all(lessThanEqual(ijk, shape - 0.5));
}

vec2 on_axes(vec3 v, ivec2 axes) {
    return vec2(v[axes.x], v[axes.y]);
}

bool gray_matter(vec3 world) {
    if (!u_has_segmentation) return false;
    vec3 ijk = (u_segmentation_from_world * vec4(world, 1.0)).xyz;
    if (!in_grid(ijk, u_segmentation_shape)) return false;
    if (u_label_count > 0) {
        float label = u_segmentation_sliced
            ? texelFetch(t_segmentation_slice, ivec2(floor(on_axes(ijk, u_segmentation_axes) + 0.5)), 0).r
            : texelFetch(t_segmentation, ivec3(floor(ijk + 0.5)), 0).r;
        for (int i = 0; i < u_label_count; ++i)
            if (abs(label - u_labels[i]) < 0.5) return true;
        return false;
    }
    if (u_segmentation_sliced)
        return texture(t_segmentation_slice, (on_axes(ijk, u_segmentation_axes) + 0.5)
                                             / on_axes(u_segmentation_shape, u_segmentation_axes)).r >= u_gray_threshold;
    return texture(t_segmentation, (ijk + 0.5) / u_segmentation_shape).r >= u_gray_threshold;
}

void main() {
    for (int j = 0; j < u_plane_count; ++j)
        if (j != u_plane && dot(u_planes[j].xyz, v_world) > u_planes[j].w) discard;   // cut away by another plane
    if (u_has_gbuffer) {
        vec4 s = texelFetch(t_position, ivec2(gl_FragCoord.xy), 0);
        if (s.w > 0.5 && -(u_view * vec4(s.xyz, 1.0)).z < v_eye_depth - 0.01) discard;  // a surface in front
    }
    vec3 ijk = (u_volume_from_world * vec4(v_world, 1.0)).xyz;
    if (!in_grid(ijk, u_volume_shape)) discard;
    float value = u_volume_sliced
        ? texture(t_volume_slice, (on_axes(ijk, u_volume_axes) + 0.5) / on_axes(u_volume_shape, u_volume_axes)).r
        : texture(t_volume, (ijk + 0.5) / u_volume_shape).r;
    if (value <= u_threshold) discard;   // outside the iso-surface
    f_code = gray_matter(v_world) ? u_gray_code : 1.0;
}
#endif
