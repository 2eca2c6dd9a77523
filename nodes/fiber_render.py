"""`FiberRender`: streamlines as ink lines with depth-dependent halos (paper §3.1, §3.4)."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Literal, Optional

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from inkgraph.errors import ParamError
from inkgraph.node import Input, Node, NodeParams, Output
from inkgraph.ports import TextureData, grow_region, index_box_corners

__all__ = ["FiberRender", "BundleStyle", "ResolvedStyle"]

Pattern = Literal["solid", "dashed", "dotted"]
Emphasis = Literal["focus", "context"]
ColorMode = Literal["ink", "orientation"]
PATTERNS = {"solid": 0, "dashed": 1, "dotted": 2}
#: inked fraction of a pattern's period, and the period as a multiple of ``dash_length``
PATTERN_ON = {"solid": 1.0, "dashed": 0.6, "dotted": 0.4}
PATTERN_PERIOD = {"solid": 1.0, "dashed": 1.0, "dotted": 0.5}


class BundleStyle(BaseModel):
    """One bundle's style; what it leaves out (None) is the node's."""

    model_config = ConfigDict(extra="forbid")
    width: Optional[float] = Field(None, gt=0, le=64, description="Strip width, core and halo, output pixels.")
    core: Optional[float] = Field(None, gt=0, le=1, description="Fraction of the width that is ink.")
    halo_depth: Optional[float] = Field(None, ge=0, le=200, description="How far back (mm) the halo's edge is pushed.")
    pattern: Optional[Pattern] = Field(None, description="solid, dashed or dotted.")
    gray: Optional[float] = Field(None, ge=0, le=1, description="Gray level of the ink on screen: 0 black .. 1 paper.")
    emphasis: Optional[Emphasis] = Field(None, description="focus: full style and halo; context: thinner, lighter, no halo.")
    color: Optional[ColorMode] = Field(None, description="ink, or orientation (red L-R, green A-P, blue S-I).")


@dataclass(frozen=True)
class ResolvedStyle:
    """How one bundle is drawn, after the node's defaults and its emphasis (for a
    legend or a vector writer).  ``width`` and ``ink_width`` are output pixels."""

    name: str
    width: float
    core: float
    halo_depth: float
    pattern: str
    gray: float
    emphasis: str
    color: str
    dash_length: float

    @property
    def ink_width(self) -> float:
        return self.width * self.core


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
        "fibers": Output("Texture", "RGBA8: r = ink (line core), g = covered (core or halo), b = the ink's gray (0 = black)."),
        "depth": Output("Texture", "R32F: eye depth of the visible line, mm (0 where none)."),
        "color": Output("Texture", "RGBA8: the core's colour by local orientation (rgb), a = 1 where a bundle is coloured so (one transparent pixel when none is); link to Composite.fiber_color."),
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
        color: ColorMode = Field("ink", description="ink: the composite's fiber ink; orientation: red left-right, green anterior-posterior, "
                                 "blue superior-inferior from each segment's direction (screen output; print stays black).")
        pattern: Pattern = Field("solid", description="Line pattern: solid, dashed or dotted, along the line.")
        dash_length: float = Field(8.0, gt=0, le=500, description="Period of the dashes (half of it for dots), output pixels at the scene centre's depth.")
        gray: float = Field(0.0, ge=0, le=1, description="Gray level of the ink on screen: 0 black .. 1 paper (print stays black).")
        emphasis: Emphasis = Field("focus", description="focus: full style and halo; context: thinner (context_width), lighter (context_gray), no halo.")
        context_width: float = Field(0.75, gt=0, le=1, description="A context bundle's ink width as a fraction of the focus's ink width (width x core).")
        context_gray: float = Field(0.55, ge=0, le=1, description="The gray of a context bundle on screen (at least; a lighter gray is kept).")
        bundles: dict[str, BundleStyle] = Field(default_factory=dict, description="Per-bundle styles by bundle name (StreamlinesSource's bundles); what a style leaves out is the node's.")

    def styles(self, names) -> list[ResolvedStyle]:
        """The style of each bundle named in ``names`` (a `StreamlinesData.names`), in order.

        Raises
        ------
        ParamError
            For a style of a bundle the streamlines do not have.
        """
        p = self.params
        names = list(names)
        unknown = [n for n in p.bundles if n not in names]
        if unknown:
            have = ", ".join(repr(n) for n in names)
            raise ParamError(f"parameter 'bundles': no bundle {unknown[0]!r} in the streamlines (bundles: {have})")
        out = []
        for name in names:
            own = p.bundles.get(name)
            get = (lambda k: getattr(own, k) if own is not None and getattr(own, k) is not None else getattr(p, k))
            width, core, halo, gray, emphasis = get("width"), get("core"), get("halo_depth"), get("gray"), get("emphasis")
            if emphasis == "context":
                # thinner, lighter, no halo: the strip is all ink
                width, core, halo, gray = width * core * p.context_width, 1.0, 0.0, max(gray, p.context_gray)
            out.append(ResolvedStyle(name, width, core, halo, get("pattern"), gray, emphasis, get("color"), p.dash_length))
        return out

    def notes(self, ctx, streamlines=None) -> list[str]:
        """No lines; but a style of a bundle the linked source does not have is the error
        the render would give, found by `inkgraph validate` without a GPU."""
        if streamlines is not None:
            try:
                self.styles(streamlines.names)
            except ParamError as e:
                raise ParamError(f"node {ctx.node_id!r} ({self.type_name}): {e}") from None
        return []

    def style_table(self, styles: list[ResolvedStyle], cam) -> np.ndarray:
        """``(B, 8)`` float32 rows the shader reads per bundle (see shaders/fiber.glsl)."""
        mm_per_px = cam.pixel_scale / max(cam.px_per_mm, 1e-9)
        rows = [
            [st.width * cam.pixel_scale, st.core, st.halo_depth, st.gray, PATTERNS[st.pattern],
             1.0 if st.color == "orientation" else 0.0,
             st.dash_length * PATTERN_PERIOD[st.pattern] * mm_per_px, PATTERN_ON[st.pattern]]
            for st in styles
        ]
        return np.asarray(rows, np.float32).reshape(-1, 8)

    def max_width(self, streamlines) -> float:
        """The widest strip of the bundles, output pixels."""
        try:
            return max(st.width for st in self.styles(streamlines.names))
        except ParamError:
            return self.params.width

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
        styles = self.styles(streamlines.names)
        color = ctx.texture(size, 4, "f1")
        depth_out = ctx.texture(size, 1, "f4")
        # a third target only when some bundle is coloured by orientation (it costs every
        # fragment a write); else the colour output is one transparent pixel
        oriented = any(st.color == "orientation" for st in styles)
        orient = ctx.texture(size if oriented else (1, 1), 4, "f1")
        if not oriented:
            with ctx.target([orient], clear=(0.0, 0.0, 0.0, 0.0)):
                pass
        table = self.style_table(styles, cam)
        shared = bool(len(table)) and bool(np.all(table[:, 1:3] == table[0, 1:3]))
        # per-segment bundles and arc lengths only when the bundles are drawn differently or
        # a line is patterned (the buffer is 8 bytes a segment, 1.3 s to make for 19 million)
        per_segment = bool(len(table)) and not (bool(np.all(table == table[0])) and all(st.pattern == "solid" for st in styles))
        prog = ctx.program("fiber", {"SHARED_STYLE": shared, "ORIENTATION": oriented, "SEGMENT_DATA": per_segment})
        targets = [color, depth_out, orient] if oriented else [color, depth_out]
        with ctx.scratch(size, depth=True) as zbuf, ctx.target(targets, zbuf, clear=(0.0, 0.0, 0.0, 0.0)):
            if streamlines.n_segments:
                p = self.params
                ctx.gpu.set_uniforms(
                    prog,
                    u_view=cam.gl(cam.view),
                    u_proj=cam.gl(cam.proj),
                    u_size=(float(size[0]), float(size[1])),
                    u_near=cam.near,
                    u_far=cam.far,
                    u_depth_cue=p.depth_cue,
                    **({"u_core": float(table[0, 1]), "u_halo_depth": float(table[0, 2])} if shared else {}),
                )
                gpu = ctx.gpu.uploads.streamlines(streamlines)   # uploaded once per context
                gpu.points.bind_to_storage_buffer(0)
                gpu.segments.bind_to_storage_buffer(1)
                if per_segment:
                    segment_data(ctx.gpu, streamlines).bind_to_storage_buffer(2)
                ctx.buffer(table.tobytes()).bind_to_storage_buffer(3)
                ctx.ctx.enable(moderngl.DEPTH_TEST)
                ctx.ctx.disable(moderngl.CULL_FACE | moderngl.BLEND)
                ctx.gpu.fullscreen(prog).render(moderngl.TRIANGLES, vertices=6 * self.drawn_segments(streamlines, ctx.preview))
                ctx.ctx.disable(moderngl.DEPTH_TEST)
        # the strips reach about half a width past their lines (a whole width of slack)
        region = self.screen_region(cam, streamlines)
        return {"fibers": TextureData(color, cam, region=region, styles=tuple(styles)), "depth": TextureData(depth_out, cam, region=region),
                "color": TextureData(orient, cam, region=region if oriented else (0, 0, 0, 0))}

    def screen_region(self, cam, streamlines):
        """The pixels this frame's strips can cover: the streamlines' box on screen, widened."""
        if not streamlines.n_segments:
            return (0, 0, 0, 0)
        lo, hi = streamlines.bounds
        return grow_region(cam.screen_region(index_box_corners(np.eye(4), lo, hi)), self.max_width(streamlines) * cam.pixel_scale + 1, cam.size)


def segment_data(gpu, lines):
    """The GPU copy of each segment's arc length at its start (mm, along its streamline)
    and its bundle, two float32 a segment in the order of the segments buffer
    (`StreamlinesData.segment_starts` in `preview_order`); uploaded once per context."""

    def make():
        order = lines.preview_order()
        starts, _ = lines.segment_starts(order)
        data = segment_arrays(lines, order, starts)
        if not len(data):
            data = np.zeros((1, 2), np.float32)
        buf = gpu.ctx.buffer(np.ascontiguousarray(data, np.float32).tobytes())
        return buf, data.nbytes

    return gpu.uploads.get(lines, "fiber segment data", make, keep_idle=True)


def segment_arrays(lines, order: np.ndarray, starts: np.ndarray) -> np.ndarray:
    """``(n_segments, 2)`` float32: arc length (mm) at each segment's start along its
    streamline, and its bundle, for segments ``starts`` (`segment_starts(order)`)."""
    pts = lines.points
    step = np.zeros(len(pts), np.float32)               # |p[i + 1] - p[i]|, in memory order
    if len(pts) > 1:
        d = pts[1:] - pts[:-1]
        step[:-1] = np.sqrt(np.einsum("ij,ij->i", d, d))
        del d
    seglen = step[starts].astype(np.float64)             # the shuffle's order: one gather
    del step
    before = np.cumsum(seglen)                           # (a cumsum casting float32 is 10x slower)
    before -= seglen                                     # along all segments, exclusive
    counts = np.maximum(lines.lengths[order] - 1, 0).astype(np.int64)
    first = np.cumsum(counts) - counts                   # each streamline's first segment
    out = np.empty((len(starts), 2), np.float32)
    out[:, 0] = before - np.repeat(np.append(before, 0.0)[first], counts)
    out[:, 1] = np.repeat(lines.bundle_ids[order], counts)
    return out
