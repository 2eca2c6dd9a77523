// The halo around fibers in the context (paper §3.4): for every pixel, the fraction
// of a 5x5 sampling grid, spanning the halo width, that falls on fibers (core or halo).
// DEPTH_SORTED: only fibers the depth-sorted composite shows count (those in front of
// the surfaces), so no halo thins a surface over a fiber hidden behind it.
//
// The grid's count is taken in two passes, as a box filter is: ROWS counts the fiber
// samples of each pixel's row of the grid (GRID taps), the second pass adds the rows'
// counts over the grid's column (GRID taps): 2 GRID taps a pixel instead of GRID^2.
// The grid's offsets round each axis apart and the frame's edge clamps each axis apart,
// so the sum is the same count, exactly.
#include "lib/fullscreen.glsl"

#ifndef DEPTH_SORTED
#define DEPTH_SORTED 0
#endif
// GRID x GRID samples over the same extent: 5 (the paper's), 3 in the editor's drag frames
#ifndef GRID
#define GRID 5
#endif
#ifndef ROWS
#define ROWS 1        // 1: each pixel's row count (of GRID); 0: the rows' counts added up
#endif
#define REACH ((GRID - 1) / 2)

#if defined FRAGMENT_SHADER
uniform vec2 u_size;
uniform float u_extent;       // half the grid's extent, framebuffer px
#if ROWS
uniform sampler2D t_fibers;   // g: covered by a fiber
#if DEPTH_SORTED
#include "lib/fiber_visibility.glsl"
uniform sampler2D t_fiber_depth;  // eye depth of the fiber, mm (nearest, like t_fibers)
uniform sampler2D t_normal;       // surfaces: w = eye depth, 0 = none (nearest)
#endif
#else
uniform sampler2D t_rows;     // the ROWS pass: r = the row's count / GRID (exact in 8 bits)
#endif
in vec2 v_uv;
layout(location = 0) out float f_halo;

// the texel under sample k of the grid along one axis, in whole pixels from ``here``
// (nearest, clamped to the edge): a tile takes the texel the whole frame takes
int tap(int here, int k, int last) {
    return clamp(here + int(floor(0.5 + float(k) * (u_extent / float(REACH)))), 0, last);
}

void main() {
    float hits = 0.0;
    ivec2 here = ivec2(gl_FragCoord.xy), last = ivec2(u_size) - 1;
    for (int k = -REACH; k <= REACH; ++k) {
#if ROWS
        ivec2 at = ivec2(tap(here.x, k, last.x), here.y);
        bool fiber = texelFetch(t_fibers, at, 0).g > 0.5;
#if DEPTH_SORTED
        fiber = fiber && fiber_visible(texelFetch(t_fiber_depth, at, 0).r, texelFetch(t_normal, at, 0).w);
#endif
        hits += fiber ? 1.0 : 0.0;
#else
        hits += floor(texelFetch(t_rows, ivec2(here.x, tap(here.y, k, last.y)), 0).r * float(GRID) + 0.5);
#endif
    }
#if ROWS
    f_halo = hits / float(GRID);
#else
    f_halo = hits / float(GRID * GRID);
#endif
}
#endif
