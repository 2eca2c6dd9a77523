"""`Outline`: silhouette and crease lines of the surfaces in a G-buffer."""
from __future__ import annotations

import math
from importlib.resources import files

from pydantic import Field

from inkgraph import Input, Node, NodeParams, Output
from inkgraph.ports import TextureData

SHADERS = str(files("inkgraph_outline") / "shaders")


class Outline(Node):
    """Ink where the surface ends (silhouettes) or folds (creases).

    A pixel is inked when a neighbour within ``width`` belongs to another object or the
    background, lies much farther away, or faces a direction more than
    ``crease_angle`` degrees away.
    """

    category = "Stylisation"
    view_dependent = True
    inputs = {"gbuffer": Input("GBuffer")}
    outputs = {"ink": Output("Mask", "Outline ink, R8: 1 = ink.")}

    class Params(NodeParams):
        width: float = Field(1.5, ge=0.5, le=20, description="Line width in output pixels.")
        crease_angle: float = Field(50.0, ge=1, le=180, description="Normal change (degrees) that counts as a crease.")
        depth_jump: float = Field(0.03, gt=0, le=1, description="Relative depth step that counts as a silhouette.")

    def screen_margin(self, camera) -> float:
        return self.params.width * camera.pixel_scale + 1

    def run(self, ctx, gbuffer):
        cam = gbuffer.camera
        ink = ctx.texture(cam.size, 1, "f1")
        prog = ctx.program("outline", root=SHADERS)   # the plugin's own shader folder
        with ctx.target([ink]):
            gbuffer.position.use(0)
            gbuffer.normal.use(1)
            ctx.gpu.set_uniforms(
                prog,
                t_position=0,
                t_normal=1,
                u_radius=self.params.width * cam.pixel_scale * 0.5,
                u_cos_crease=math.cos(math.radians(self.params.crease_angle)),
                u_depth_jump=self.params.depth_jump,
            )
            ctx.gpu.draw_fullscreen(prog)
        return {"ink": TextureData(ink, cam, display="ink")}
