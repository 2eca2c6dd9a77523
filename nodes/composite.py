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

    With a cutting-plane mask on ``cut``, the cut faces are then painted in paper
    colour over the layers and ``cut_ink`` (stipples, contours) drawn on top, in the
    order of paper §3.4: hatching, the white cutting planes, then the stipples where
    the mask says.  The result is an RGBA8 image of the frame: the figure.
    """

    category = "Output"
    view_dependent = True
    inputs = {
        "layers": Input("Mask", multiple=True, description="Ink masks, drawn in link order."),
        "cut": Input("Mask", required=False, description="PlaneMask's mask: its cut faces are painted in paper colour over the layers."),
        "cut_ink": Input("Mask", required=False, multiple=True, description="Ink drawn after the cut faces (stipples, contours), in link order."),
    }
    outputs = {"image": Output("Image", "The composed RGBA8 image.")}

    class Params(NodeParams):
        paper: Vec3 = Field((1.0, 1.0, 1.0), description="Background colour, RGB 0..1.")
        ink: Vec3 = Field((0.0, 0.0, 0.0), description="Ink colour, RGB 0..1 (gray de-emphasises, paper §3.5).")

    def run(self, ctx, layers, cut=None, cut_ink=()):
        cut_ink = list(cut_ink or [])
        cam = next((l.camera for l in [*layers, *([cut] if cut is not None else []), *cut_ink] if l.camera is not None), ctx.camera)
        size = cam.size if cam is not None else ctx.size
        img = ctx.texture(size, 4, "f1")
        prog = ctx.program("composite")
        with ctx.target([img], clear=(*self.params.paper, 1.0)):
            ctx.ctx.enable(moderngl.BLEND)
            ctx.ctx.blend_func = moderngl.SRC_ALPHA, moderngl.ONE_MINUS_SRC_ALPHA, moderngl.ZERO, moderngl.ONE
            prog["u_size"].value = (float(size[0]), float(size[1]))
            prog["u_ink"].value = tuple(self.params.ink)
            prog["t_ink"].value = 0
            prog["u_paper"].value = tuple(self.params.paper)
            prog["u_cut"].value = False
            for layer in layers:
                _draw(ctx, prog, layer)
            if cut is not None:
                prog["u_cut"].value = True    # paper colour wherever the mask is non-zero
                _draw(ctx, prog, cut, linear=False)
                prog["u_cut"].value = False
            for layer in cut_ink:
                _draw(ctx, prog, layer)
            ctx.ctx.disable(moderngl.BLEND)
            ctx.ctx.blend_func = moderngl.DEFAULT_BLENDING
        return {"image": TextureData(img, cam)}


def _draw(ctx, prog, layer, linear: bool = True) -> None:
    """One fullscreen pass over ``layer`` (sampled linearly: it may be of another size)."""
    if linear:
        layer.texture.filter = (ctx.ctx.LINEAR, ctx.ctx.LINEAR)
    layer.texture.use(0)
    ctx.gpu.draw_fullscreen(prog)
    layer.texture.filter = (ctx.ctx.NEAREST, ctx.ctx.NEAREST)
