"""`FiberRender`: streamlines as ink lines with depth-dependent halos (paper §3.1, §3.4)."""
from __future__ import annotations

import numpy as np
from pydantic import Field

from inkgraph.node import Input, Node, NodeParams, Output
from inkgraph.ports import TextureData, grow_region, index_box_corners

__all__ = ["FiberRender"]


class FiberRender(Node):
    """Draw fiber tracts as black lines with white depth-dependent halos [Everts et al. 2009].

    Each line is a view-aligned strip whose core is ink and whose halo is pushed back
    in depth with the distance from the core: a line cuts a gap into lines behind it
    but not into lines at about its own depth, so dense bundles stay dark.  Lines thin
    with depth (depth cueing).  The strips are built in the vertex shader from the
    points on the GPU; nothing is done per streamline on the CPU per frame.  Interactive
    previews may draw a level of detail (``lod_segments``); final renders draw all.
    """

    category = "Fibers"
    view_dependent = True
    inputs = {"streamlines": Input("Streamlines")}
    outputs = {
        "fibers": Output("Texture", "RGBA8: r = ink (line core), g = covered (core or halo)."),
        "depth": Output("Texture", "R32F: eye depth of the visible line, mm (0 where none)."),
    }

    class Params(NodeParams):
        width: float = Field(4.0, gt=0, le=64, description="Strip width, core and halo, in output pixels.")
        core: float = Field(0.4, gt=0, le=1, description="Fraction of the width that is ink.")
        halo_depth: float = Field(4.0, ge=0, le=200, description="How far back (mm) the halo's edge is pushed: larger separates more.")
        depth_cue: float = Field(0.4, ge=0, lt=1, description="Fraction of the width lost at the far end of the scene.")
        lod_segments: int = Field(
            300_000, ge=0, le=1_000_000_000,
            description="Level of detail: an interactive preview (the editor) draws at most this many segments, "
            "whole streamlines evenly spread over the bundles, the same ones every frame; 0 = all. "
            "Final renders draw every streamline.",
        )

    def drawn_segments(self, streamlines, preview: bool) -> int:
        """Segments this frame draws: all, or in a preview the whole streamlines within budget.

        The GPU copy's segments are ordered streamline by streamline in a fixed shuffle
        (`StreamlinesData.preview_order`), so a prefix is an even subset.
        """
        n, budget = streamlines.n_segments, self.params.lod_segments
        if not preview or budget == 0 or n <= budget:
            return n
        k = int(np.searchsorted(streamlines.segment_cuts, budget, side="right"))
        return int(streamlines.segment_cuts[k - 1]) if k else 0

    def preview_differs(self, streamlines) -> bool:
        return self.drawn_segments(streamlines, preview=True) < streamlines.n_segments

    def run(self, ctx, streamlines):
        import moderngl  # a frame needs GL; listing and validating nodes do not
        cam = ctx.camera
        size = cam.size
        color = ctx.texture(size, 4, "f1")
        depth_out = ctx.texture(size, 1, "f4")
        prog = ctx.program("fiber")
        with ctx.scratch(size, depth=True) as zbuf, ctx.target([color, depth_out], zbuf, clear=(0.0, 0.0, 0.0, 0.0)):
            if streamlines.n_segments:
                p = self.params
                ctx.gpu.set_uniforms(
                    prog,
                    u_view=cam.gl(cam.view),
                    u_proj=cam.gl(cam.proj),
                    u_size=(float(size[0]), float(size[1])),
                    u_width=p.width * cam.pixel_scale,
                    u_near=cam.near,
                    u_far=cam.far,
                    u_depth_cue=p.depth_cue,
                    u_core=p.core,
                    u_halo_depth=p.halo_depth,
                )
                gpu = ctx.gpu.uploads.streamlines(streamlines)   # uploaded once per context
                gpu.points.bind_to_storage_buffer(0)
                gpu.segments.bind_to_storage_buffer(1)
                ctx.ctx.enable(moderngl.DEPTH_TEST)
                ctx.ctx.disable(moderngl.CULL_FACE | moderngl.BLEND)
                ctx.gpu.fullscreen(prog).render(moderngl.TRIANGLES, vertices=6 * self.drawn_segments(streamlines, ctx.preview))
                ctx.ctx.disable(moderngl.DEPTH_TEST)
        # the strips reach about half a width past their lines (a whole width of slack)
        region = self.screen_region(cam, streamlines)
        return {"fibers": TextureData(color, cam, region=region), "depth": TextureData(depth_out, cam, region=region)}

    def screen_region(self, cam, streamlines):
        """The pixels this frame's strips can cover: the streamlines' box on screen, widened."""
        if not streamlines.n_segments:
            return (0, 0, 0, 0)
        lo, hi = streamlines.bounds
        return grow_region(cam.screen_region(index_box_corners(np.eye(4), lo, hi)), self.params.width * cam.pixel_scale + 1, cam.size)
