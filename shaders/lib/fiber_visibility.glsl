// Whether a fiber shows in a depth-sorted composite (paper §3.4): where no surface
// lies at the pixel (surface depth 0), or where the fiber is nearer than the surface.
// Composite's fiber pass and Halo's fiber count share it, so the halo thins the
// context exactly where the composite draws the fibers it stands for.
bool fiber_visible(float fiber_depth, float surface_depth) {
    return surface_depth <= 0.0 || fiber_depth <= surface_depth;
}
