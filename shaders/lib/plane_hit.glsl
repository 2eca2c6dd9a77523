// Which cutting plane a pixel of PlaneMask's mask shows, and the world point it shows.
// A gray id names its plane; for white matter (and any other code) the plane is the one
// whose point along the pixel's ray is nearest among those no other plane cuts away,
// preferring planes seen from their removed side: any point in front of a visible cut
// lies on that cut's removed side, so another plane's point there is cut away (the
// same rule PlaneMask's depth test applies, without its volume test).
uniform mat4 u_world_from_clip;   // inverse(proj * view)
uniform vec4 u_planes[6];         // (n, d): removed where dot(n, x) > d
uniform int u_plane_count;

// The ray through framebuffer point `frag`: origin on the near plane, direction to the far one.
void pixel_ray(vec2 frag, vec2 size, out vec3 o, out vec3 d) {
    vec2 ndc = frag / size * 2.0 - 1.0;
    vec4 a = u_world_from_clip * vec4(ndc, -1.0, 1.0);
    vec4 b = u_world_from_clip * vec4(ndc, 1.0, 1.0);
    o = a.xyz / a.w;
    d = b.xyz / b.w - o;
}

// Where the ray through `frag` meets plane k (for exact derivatives across a pixel).
vec3 plane_point(int k, vec2 frag, vec2 size) {
    vec3 o, d;
    pixel_ray(frag, size, o, d);
    return o + (u_planes[k].w - dot(u_planes[k].xyz, o)) / dot(u_planes[k].xyz, d) * d;
}

// -1 where no plane is hit; otherwise the plane's index, and its point in `world`.
int plane_at(float code, vec2 frag, vec2 size, out vec3 world) {
    vec3 o, d;
    pixel_ray(frag, size, o, d);
    int best = -1;
    float best_t = 1e30;
    bool best_facing = false;
    world = vec3(0.0);
    int named = code < 254.5 && code > 39.5 ? int(floor((code - 40.0) / 32.0 + 0.5)) : -1;
    for (int k = 0; k < u_plane_count; ++k) {
        if (named >= 0 && k != named) continue;
        float den = dot(u_planes[k].xyz, d);
        if (abs(den) < 1e-12) continue;
        float t = (u_planes[k].w - dot(u_planes[k].xyz, o)) / den;
        if (t <= 0.0 && named < 0) continue;
        vec3 p = o + t * d;
        bool cut = false;
        for (int j = 0; j < u_plane_count; ++j)
            if (j != k && dot(u_planes[j].xyz, p) > u_planes[j].w + 1e-3) cut = true;
        if (cut && named < 0) continue;
        bool facing = den < 0.0;
        bool better = best < 0 || (facing && !best_facing) || (facing == best_facing && t < best_t);
        if (better) {
            best = k;
            best_t = t;
            best_facing = facing;
            world = p;
        }
    }
    return best;
}
