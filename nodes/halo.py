"""`Halo`: how much of each pixel's neighbourhood is fiber, to thin the context (paper §3.4)."""
from __future__ import annotations

from pydantic import Field

from inkgraph.errors import ParamError
from inkgraph.node import Input, Node, NodeParams, Output
from inkgraph.ports import TextureData, grow_region

__all__ = ["Halo"]

#: The sampling grid's side (paper §3.4: 5x5); shaders/halo.glsl's GRID define.
GRID = 5
#: The sampling grid's side in a preview frame (the editor's drag frames): 3x3 samples over
#: the same extent, 6 taps a pixel in the two passes against the 5x5's 10 (a fig01 drag
#: frame at 468x444: 2.7 against 3.6 ms; 7 against 16-21 ms when one pass took 9 and 25).
PREVIEW_GRID = 3


class Halo(Node):
    """The fraction of fiber pixels in a 5x5 grid around each pixel (paper §3.4).

    Fed to `HatchLayer`'s ``halo`` input it thins (and optionally lightens) the hatching
    near fibers: a continuous transition from context to focus without transparency.
    The grid's extent is the halo's width.

    With ``fiber_depth`` and ``gbuffer`` (the ones a depth-sorted `Composite` gets),
    only fibers in front of the surfaces count: the context is thinned where the
    fibers it makes room for are seen, never over a fiber hidden behind a surface
    (paper §3.4).  Without them every fiber counts, as in a see-through composite.
    """

    category = "Fibers"
    view_dependent = True
    inputs = {
        "fibers": Input("Texture", description="FiberRender's fibers (g = covered)."),
        "fiber_depth": Input("Texture", required=False, description="FiberRender's depth: with gbuffer, only fibers in front of the surfaces count."),
        "gbuffer": Input("GBuffer", required=False, description="The surfaces that hide fibers in a depth-sorted composite."),
    }
    outputs = {"halo": Output("Mask", "Fraction 0..1 of fiber pixels around each pixel.")}

    class Params(NodeParams):
        width: float = Field(12.0, gt=0, le=200, description="Extent of the 5x5 sampling grid, output pixels.")

    def preview_differs(self, **_) -> bool:
        return PREVIEW_GRID != GRID

    def screen_margin(self, camera) -> float:
        return self.params.width * camera.pixel_scale + 1.0

    def run(self, ctx, fibers, fiber_depth=None, gbuffer=None):
        if (fiber_depth is None) != (gbuffer is None):
            given, missing = ("fiber_depth", "gbuffer") if gbuffer is None else ("gbuffer", "fiber_depth")
            raise ParamError(f"input {given!r} is linked but {missing!r} is not: a depth-sorted halo needs both (a see-through one neither)")
        depth_sorted = gbuffer is not None
        cam = fibers.camera or ctx.camera
        size = fibers.size
        out = ctx.texture(size, 1, "f1")
        grid = PREVIEW_GRID if ctx.preview else GRID
        rows_prog = ctx.program("halo", {"DEPTH_SORTED": depth_sorted, "GRID": grid, "ROWS": True})
        sum_prog = ctx.program("halo", {"DEPTH_SORTED": False, "GRID": grid, "ROWS": False})
        extent = self.params.width * cam.pixel_scale
        # the grid reaches `extent` pixels: beyond that around the fibers' region, no halo
        region = grow_region(fibers.region, extent + 1, size)
        # the second pass reads the rows' counts `extent` pixels above and below its region
        rows_region = grow_region(region, extent + 1, size)
        bindings, uniforms = [(0, fibers.texture, "nearest")], {}
        if depth_sorted:
            bindings += [(1, fiber_depth.texture, "nearest"), (2, gbuffer.normal, "nearest")]
            uniforms = {"t_fiber_depth": 1, "t_normal": 2}
        common = dict(u_size=(float(size[0]), float(size[1])), u_extent=extent)
        with ctx.scratch(size, 1, "f1") as rows:
            with ctx.target([rows]), ctx.gpu.sampling(*bindings):
                ctx.gpu.set_uniforms(rows_prog, t_fibers=0, **common, **uniforms)
                ctx.gpu.draw_fullscreen(rows_prog, rows_region)
            with ctx.target([out], clear=None if region is None else (0.0, 0.0, 0.0, 0.0)), \
                    ctx.gpu.sampling((0, rows, "nearest")):
                ctx.gpu.set_uniforms(sum_prog, t_rows=0, **common)
                ctx.gpu.draw_fullscreen(sum_prog, region)
        return {"halo": TextureData(out, cam, region=region)}
