"""`Composite`: context and focus layers into the final RGBA image (paper §3.4, §3.5)."""
from __future__ import annotations

from typing import Literal

import numpy as np
from pydantic import Field

from inkgraph.errors import ParamError
from inkgraph.node import Input, Node, NodeParams, Output
from inkgraph.ports import TextureData
from inkgraph.view import Vec3

__all__ = ["Composite"]

MAX_LAYERS = 8


class Composite(Node):
    """Compose the figure: ink layers (hatching...) over paper, then the fibers.

    Fibers are depth-sorted against the surfaces of ``gbuffer`` (hidden ones stay
    hidden, paper §3.4) or drawn see-through (paper Fig. 10).  ``style`` de-emphasises
    the context (paper §3.5): ``screen`` draws context marks in gray and fibers in
    black; ``print`` draws everything pure black on white; ``custom`` uses ``ink``.
    """

    category = "Output"
    view_dependent = True
    inputs = {
        "layers": Input("Mask", required=False, multiple=True, description="Context ink masks, drawn in link order."),
        "fibers": Input("Texture", required=False, description="FiberRender's fibers."),
        "fiber_depth": Input("Texture", required=False, description="FiberRender's depth, for depth-sorted compositing."),
        "gbuffer": Input("GBuffer", required=False, description="The surfaces that may hide fibers."),
    }
    outputs = {"image": Output("Image", "The composed RGBA8 image.")}

    class Params(NodeParams):
        style: Literal["custom", "screen", "print"] = Field("custom", description="screen: gray context, black fibers; print: pure black and white; custom: the ink colour.")
        mode: Literal["depth_sorted", "see_through"] = Field("depth_sorted", description="Hide fibers behind surfaces, or show them through (paper Fig. 10).")
        paper: Vec3 = Field((1.0, 1.0, 1.0), description="Background colour, RGB 0..1.")
        ink: Vec3 = Field((0.0, 0.0, 0.0), description="Context ink colour (style 'custom'), RGB 0..1.")
        screen_gray: float = Field(0.55, ge=0, le=1, description="Gray level of context marks in style 'screen'.")
        fiber_ink: Vec3 = Field((0.0, 0.0, 0.0), description="Colour of the fibers' cores.")

    def context_ink(self) -> tuple[float, float, float]:
        p = self.params
        if p.style == "screen":
            return (p.screen_gray,) * 3
        if p.style == "print":
            return (0.0, 0.0, 0.0)
        return tuple(p.ink)

    def run(self, ctx, layers, fibers=None, fiber_depth=None, gbuffer=None):
        p = self.params
        sources = list(layers) + [x for x in (fibers,) if x is not None]
        cam = next((l.camera for l in sources if l.camera is not None), ctx.camera)
        size = cam.size if cam is not None else ctx.size
        img = ctx.texture(size, 4, "f1")
        binary = p.style == "print"
        if len(layers) > MAX_LAYERS:
            raise ParamError(f"{len(layers)} ink layers linked into 'layers'; Composite takes at most {MAX_LAYERS}")
        with ctx.target([img], clear=(*p.paper, 1.0)):
            if layers:
                prog = ctx.program("composite", {"BINARY": binary, "LAYERS": len(layers)})
                for k, layer in enumerate(layers):
                    layer.texture.filter = (ctx.ctx.LINEAR, ctx.ctx.LINEAR)
                    layer.texture.use(k)
                ctx.gpu.set_uniforms(
                    prog,
                    u_size=(float(size[0]), float(size[1])),
                    u_ink=self.context_ink(),
                    u_paper=tuple(p.paper),
                    t_ink=np.arange(len(layers), dtype="i4").tobytes(),
                )
                ctx.gpu.draw_fullscreen(prog)
                for layer in layers:
                    layer.texture.filter = (ctx.ctx.NEAREST, ctx.ctx.NEAREST)
            if fibers is not None:
                fprog = ctx.program("composite_fibers")
                fibers.texture.use(0)
                sorted_ = p.mode == "depth_sorted" and gbuffer is not None and fiber_depth is not None
                if fiber_depth is not None:
                    fiber_depth.texture.use(1)
                if gbuffer is not None:
                    gbuffer.normal.use(2)
                ctx.gpu.set_uniforms(
                    fprog,
                    t_fibers=0,
                    t_fiber_depth=1,
                    t_normal=2,
                    u_depth_sorted=sorted_,
                    u_has_surfaces=gbuffer is not None,
                    u_ink=tuple(p.fiber_ink),
                    u_paper=tuple(p.paper),
                    u_size=(float(size[0]), float(size[1])),
                )
                ctx.gpu.draw_fullscreen(fprog)
        return {"image": TextureData(img, cam)}
