"""`GBuffer`: rasterise surfaces into deferred-shading buffers (paper §3.2.2)."""
from __future__ import annotations

import numpy as np
from pydantic import Field

from inkgraph.node import Input, Node, NodeParams, Output
from inkgraph.ports import GBufferData, PlanesData, union_regions

__all__ = ["GBuffer"]

_GL_CLIP_DISTANCE0 = 0x3000


class GBuffer(Node):
    """Render one or more meshes into a G-buffer of the current view.

    World positions are kept as 32-bit floats (the paper notes that lower precision
    gives jagged hatching lines when zooming in); each mesh writes its object id so
    later passes can treat objects apart.  With ``clip`` connected, whatever lies on
    the positive side of a cutting plane is clipped away (paper §3.3), so the inside
    of the surfaces shows.
    """

    category = "Rendering"
    view_dependent = True
    inputs = {
        "meshes": Input("Mesh", multiple=True, description="Surfaces to rasterise, each with its object id."),
        "clip": Input("Planes", required=False, description="Cutting planes; the side each normal points to is removed."),
    }
    outputs = {"gbuffer": Output("GBuffer", "Positions (RGBA32F, id in w), normals (depth in w), depth.")}

    class Params(NodeParams):
        clip_objects: list[int] = Field(default_factory=list, description="Object ids the cutting planes clip; empty = all (a tumour can stay whole inside a cut brain).")
        cull_back_faces: bool = Field(
            False,
            description="Skip the faces turned away from the viewer, about a third faster on a software "
            "rasteriser. Only for closed surfaces: a hole would show as a pinhole. Never applied to a clipped "
            "surface or one the near plane cuts.",
        )

    def preview_differs(self, meshes, clip=None) -> bool:
        return any(m.lod is not None for m in meshes)

    def run(self, ctx, meshes, clip=None):
        import moderngl  # a frame needs GL; listing and validating nodes do not
        cam = ctx.camera
        size = cam.size
        pos = ctx.texture(size, 4, "f4")
        nrm = ctx.texture(size, 4, "f2")
        depth = ctx.texture(size, depth=True)
        prog = ctx.program("gbuffer")
        with ctx.target([pos, nrm], depth, clear=(0.0, 0.0, 0.0, 0.0)):
            ctx.ctx.enable(moderngl.DEPTH_TEST)
            ctx.ctx.disable(moderngl.CULL_FACE | moderngl.BLEND)
            fwd = cam.center - cam.eye
            n_clip = len(clip) if clip is not None else 0
            equations = np.zeros((PlanesData.MAX_PLANES, 4), "f4")
            if n_clip:
                equations[:n_clip] = clip.equations()
            ctx.gpu.set_uniforms(
                prog,
                u_view=cam.gl(cam.view),
                u_proj=cam.gl(cam.proj),
                u_eye=tuple(float(x) for x in cam.eye),
                u_view_dir=tuple(float(x) for x in fwd / np.linalg.norm(fwd)),
                u_orthographic=cam.orthographic,
                u_clip=equations.tobytes(),
                u_clip_count=n_clip,
            )
            for i in range(n_clip):
                ctx.ctx.enable_direct(_GL_CLIP_DISTANCE0 + i)
            regions: dict[int, list] = {}
            for mesh in (m.for_frame(ctx.preview) for m in meshes):
                if mesh.empty:
                    continue
                regions.setdefault(mesh.object_id, []).append(cam.screen_region(mesh.outline_points()))
                clipped = n_clip > 0 and (not self.params.clip_objects or mesh.object_id in self.params.clip_objects)
                ctx.gpu.set_uniforms(prog, u_object_id=float(mesh.object_id), u_clip_count=n_clip if clipped else 0)
                front = self._front_face(cam, mesh) if self.params.cull_back_faces and not clipped else None
                if front is not None:
                    ctx.ctx.front_face = front
                    ctx.ctx.enable(moderngl.CULL_FACE)
                vao = mesh.vertex_array(ctx.ctx, prog, "a_position", "a_normal")
                try:
                    vao.render(moderngl.TRIANGLES, vertices=mesh.draw_count)
                finally:
                    vao.release()
                    if front is not None:
                        ctx.ctx.disable(moderngl.CULL_FACE)
                        ctx.ctx.front_face = "ccw"
            for i in range(n_clip):
                ctx.ctx.disable_direct(_GL_CLIP_DISTANCE0 + i)
            ctx.ctx.disable(moderngl.DEPTH_TEST)
        # the pixels the surfaces (each object's) can reach: later screen passes shade only those
        per_object = {oid: union_regions(r, size) for oid, r in regions.items()}
        return {"gbuffer": GBufferData(pos, nrm, depth, cam, union_regions(per_object.values(), size), per_object)}

    @staticmethod
    def _front_face(cam, mesh) -> str | None:
        """The winding GL must keep for ``mesh`` in this view, or None to draw both sides.

        Culling shows the same image only for a closed surface seen from outside: none
        of its points may lie behind the near plane (or the eye), where its inside
        would show.
        """
        if mesh.winding == 0:
            return None
        points = mesh.outline_points()
        eye_depth = -(points @ cam.view[:3, :3].T + cam.view[:3, 3])[:, 2]
        if not len(points) or eye_depth.min() <= cam.near * (1 + 1e-6):
            return None
        # the view is a rotation (det +1); a mirrored one would swap the windings
        ccw = mesh.winding * np.sign(np.linalg.det(cam.view[:3, :3])) > 0
        return "ccw" if ccw else "cw"

