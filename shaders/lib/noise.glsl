// Stable value noise in world space: the same position always gives the same value,
// so strokes perturbed by it do not flicker between frames.
float ink_hash(vec3 p) {
    p = fract(p * 0.3183099 + vec3(0.71, 0.113, 0.419));
    p *= 17.0;
    return fract(p.x * p.y * p.z * (p.x + p.y + p.z));
}

float ink_noise(vec3 x) {   // smooth, in [-0.5, 0.5]
    vec3 i = floor(x);
    vec3 f = fract(x);
    f = f * f * (3.0 - 2.0 * f);
    float n = mix(mix(mix(ink_hash(i + vec3(0, 0, 0)), ink_hash(i + vec3(1, 0, 0)), f.x),
                      mix(ink_hash(i + vec3(0, 1, 0)), ink_hash(i + vec3(1, 1, 0)), f.x), f.y),
                  mix(mix(ink_hash(i + vec3(0, 0, 1)), ink_hash(i + vec3(1, 0, 1)), f.x),
                      mix(ink_hash(i + vec3(0, 1, 1)), ink_hash(i + vec3(1, 1, 1)), f.x), f.y), f.z);
    return n - 0.5;
}
