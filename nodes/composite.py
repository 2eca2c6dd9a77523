"""`Composite`: ink layers laid over paper into the final RGBA image (paper §3.4)."""
from __future__ import annotations

import moderngl
from pydantic import Field

from inkgraph.node import Input, Node, NodeParams, Output
from inkgraph.ports import TextureData
from inkgraph.view import Vec3

__all__ = ["Composite"]


class Composite(Node):
    """Compose ink layers (hatching...) in link order over a paper colour.

    The result is an RGBA8 image of the frame: the figure.
    """

    category = "Output"
    view_dependent = True
    inputs = {"layers": Input("Mask", multiple=True, description="Ink masks, drawn in link order.")}
    outputs = {"image": Output("Image", "The composed RGBA8 image.")}

    class Params(NodeParams):
        paper: Vec3 = Field((1.0, 1.0, 1.0), description="Background colour, RGB 0..1.")
        ink: Vec3 = Field((0.0, 0.0, 0.0), description="Ink colour, RGB 0..1 (gray de-emphasises, paper §3.5).")

    def run(self, ctx, layers):
        cam = next((l.camera for l in layers if l.camera is not None), ctx.camera)
        size = cam.size if cam is not None else ctx.size
        img = ctx.texture(size, 4, "f1")
        prog = ctx.program("composite")
        with ctx.target([img], clear=(*self.params.paper, 1.0)):
            ctx.ctx.enable(moderngl.BLEND)
            ctx.ctx.blend_func = moderngl.SRC_ALPHA, moderngl.ONE_MINUS_SRC_ALPHA, moderngl.ZERO, moderngl.ONE
            ctx.gpu.set_uniforms(prog, u_size=(float(size[0]), float(size[1])), u_ink=tuple(self.params.ink), t_ink=0)
            for layer in layers:
                layer.texture.filter = (ctx.ctx.LINEAR, ctx.ctx.LINEAR)
                layer.texture.use(0)
                ctx.gpu.draw_fullscreen(prog)
                layer.texture.filter = (ctx.ctx.NEAREST, ctx.ctx.NEAREST)
            ctx.ctx.disable(moderngl.BLEND)
            ctx.ctx.blend_func = moderngl.DEFAULT_BLENDING
        return {"image": TextureData(img, cam)}
