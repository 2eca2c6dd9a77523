"""`Halo`: how much of each pixel's neighbourhood is fiber, to thin the context (paper §3.4)."""
from __future__ import annotations

from pydantic import Field

from inkgraph.node import Input, Node, NodeParams, Output
from inkgraph.ports import TextureData, grow_region

__all__ = ["Halo"]


class Halo(Node):
    """The fraction of fiber pixels in a 5x5 grid around each pixel (paper §3.4).

    Fed to `HatchLayer`'s ``halo`` input it thins (and optionally lightens) the hatching
    near fibers: a continuous transition from context to focus without transparency.
    The grid's extent is the halo's width.
    """

    category = "Fibers"
    view_dependent = True
    inputs = {"fibers": Input("Texture", description="FiberRender's fibers (g = covered).")}
    outputs = {"halo": Output("Mask", "Fraction 0..1 of fiber pixels around each pixel.")}

    class Params(NodeParams):
        width: float = Field(12.0, gt=0, le=200, description="Extent of the 5x5 sampling grid, output pixels.")

    def screen_margin(self, camera) -> float:
        return self.params.width * camera.pixel_scale + 1.0

    def run(self, ctx, fibers):
        cam = fibers.camera or ctx.camera
        size = fibers.size
        out = ctx.texture(size, 1, "f1")
        prog = ctx.program("halo")
        extent = self.params.width * cam.pixel_scale
        # the grid reaches `extent` pixels: beyond that around the fibers' region, no halo
        region = grow_region(fibers.region, extent + 1, size)
        with ctx.target([out], clear=None if region is None else (0.0, 0.0, 0.0, 0.0)), \
                ctx.gpu.sampling((0, fibers.texture, "nearest")):
            ctx.gpu.set_uniforms(prog, t_fibers=0, u_size=(float(size[0]), float(size[1])), u_extent=extent)
            ctx.gpu.draw_fullscreen(prog, region)
        return {"halo": TextureData(out, cam, region=region)}
