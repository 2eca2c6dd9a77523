"""`HatchLayer`: slice-based hatching guided by ambient occlusion (paper §3.2.2-3.2.3)."""
from __future__ import annotations

import math
from contextlib import ExitStack
from typing import Literal

import numpy as np
from pydantic import Field, field_validator
from scipy import ndimage

from inkgraph.node import Input, Node, NodeParams, Output
from inkgraph.ports import TextureData
from inkgraph.view import Vec3

__all__ = ["HatchLayer", "growth_for_fraction"]

# How the half-spacing family grows in (shaders/hatch.glsl): new line m has rank
# bitreverse(m) / 256 and grows over [rank (1 - eps), rank (1 - eps) + eps] of the growth
# parameter, along each GROW_PERIOD coarse spacings of world length, with ends tapered
# over TAPER_WIDTHS line widths.
GROW_EPS = 1.0 / 32.0
GROW_PERIOD = 64.0
TAPER_WIDTHS = 3.0
_EIGHT = np.ones((3, 3), bool)   # the strokes' connectivity: 8-neighbours
_RANKS = np.array([int(f"{m:08b}"[::-1], 2) for m in range(256)]) / 256.0


def growth_for_fraction(fraction: float) -> float:
    """The growth parameter at which the new lines' drawn length is ``fraction`` of theirs in all.

    Each new line's drawn share is ``clamp((g - rank (1 - eps)) / eps, 0, 1)``; their mean
    rises monotonically from 0 (g = 0) to 1 (g = 1), and is inverted by bisection so the
    tone stays exactly that of the octave blend."""
    f = min(max(float(fraction), 0.0), 1.0)
    lo, hi = 0.0, 1.0
    for _ in range(40):
        g = 0.5 * (lo + hi)
        drawn = np.clip((g - _RANKS * (1.0 - GROW_EPS)) / GROW_EPS, 0.0, 1.0).mean()
        lo, hi = (g, hi) if drawn < f else (lo, g)
    return 0.5 * (lo + hi)


class HatchLayer(Node):
    """Hatch surfaces with lines where parallel cutting planes cross them.

    Each entry of ``directions`` is the normal of one family of cutting surfaces, a
    layer; the first layer appears where the ambient occlusion falls below ``lit``,
    each further (cross-hatching) layer ``step`` darker, and below ``dark`` the lines
    widen until they merge (paper Fig. 6).  ``width`` and ``spacing`` are in output
    pixels, and the spacing adapts to the zoom so the tone stays the same: with
    ``zoom_adapt='octaves'`` lines stay put on the surface and whole new ones grow in
    between, one after another, as one zooms in (paper Fig. 4).

    Lines are drawn as a pen would: a line the occlusion selects keeps going while the
    occlusion stays within ``hysteresis`` of the threshold, strokes shorter than
    ``min_length`` widths are not drawn (a pass over each layer's connected line
    pixels, `_strokes`), ends may taper (``taper``) and the ``wobble`` is a warp fixed
    to the surface.
    """

    category = "Stylisation"
    view_dependent = True
    inputs = {
        "gbuffer": Input("GBuffer"),
        "ao": Input("Texture", required=False, description="Ambient occlusion (1 = lit); without it every layer hatches."),
        "halo": Input("Mask", required=False, description="Halo's fiber fraction: thins (and lightens) lines near fibers."),
    }
    outputs = {"ink": Output("Mask", "Ink coverage, R8: 1 = ink.")}

    class Params(NodeParams):
        spacing: float = Field(7.0, ge=1.5, le=400, description="Distance between lines, output pixels at the scene centre.")
        width: float = Field(1.25, ge=0.5, le=40, description="Line width in output pixels.")
        directions: list[Vec3] = Field(default_factory=lambda: [(0.0, 0.0, 1.0), (1.0, 0.0, 0.3)], min_length=1, max_length=4, description="Plane normal of each layer (world RAS); later layers cross-hatch darker regions.")
        ao_guided: bool = Field(True, description="Let ambient occlusion decide where each layer is drawn.")
        lit: float = Field(0.8, ge=0, le=1, description="Occlusion value at and above which no line is drawn.")
        step: float = Field(0.15, ge=0, le=1, description="How much darker each further layer starts.")
        dark: float = Field(0.25, ge=0, le=1, description="Below this value lines widen towards solid black.")
        dark_gain: float = Field(2.0, ge=0, le=20, description="Line widening at full occlusion (1 + gain).")
        offset: float = Field(0.0, ge=-1000, le=1000, description="Shift of the planes along their normals, mm.")
        surface: Literal["planes", "folded", "cylinders", "spheres"] = Field("planes", description="Cutting surfaces: planes P.N; folded |P-C|.N (the paper's rounded variant); cylinders about N; spheres about the scene centre C.")
        zoom_adapt: Literal["octaves", "continuous"] = Field("octaves", description="Keep lines in place and add new ones between them (octaves), or rescale the spacing continuously (the paper's simple method).")
        wobble: float = Field(0.0, ge=0, le=1, description="Hand-drawn look: stable noise displacing lines, as a fraction of the spacing at zoom 1; fixed to the surface, so it does not swim when the view turns or zooms (paper §4.3 future work).")
        wobble_scale: float = Field(12.0, gt=0, le=500, description="Size of the wobble's noise features, mm.")
        objects: list[int] = Field(default_factory=list, description="Object ids to hatch; empty = all.")
        halo_thin: float = Field(0.9, ge=0, le=1, description="With a halo input: fraction of the line width lost where the halo is full.")
        halo_fade: float = Field(0.0, ge=0, le=1, description="With a halo input: how much lighter lines get where the halo is full.")
        taper: float = Field(0.0, ge=0, le=0.5, description="Tapered stroke ends: lines thin to a point over this much occlusion before the place where the occlusion ends them (0: full width to the end).")
        hysteresis: float = Field(0.02, ge=0, le=0.5, description="Occlusion band around each layer's threshold in which a line the occlusion selects keeps going (0: a hard threshold).")
        min_length: float = Field(4.0, ge=0, le=100, description="Strokes shorter than this many line widths are not drawn (0: all are).")

        @field_validator("directions")
        @classmethod
        def _nonzero(cls, v):
            for i, d in enumerate(v):
                if np.linalg.norm(d) < 1e-9:
                    raise ValueError(f"direction {i} is the zero vector")
            return v

        @field_validator("objects")
        @classmethod
        def _ids(cls, v):
            for i in v:
                if not 1 <= i <= 255:
                    raise ValueError(f"object id {i} is outside 1..255")
            return v

    def run(self, ctx, gbuffer, ao=None, halo=None):
        p = self.params
        cam = gbuffer.camera
        size = cam.size
        ink = ctx.texture(size, 1, "f1")
        guided = p.ao_guided and ao is not None
        octaves = p.zoom_adapt == "octaves"
        strokes = p.min_length > 0 or (guided and p.hysteresis > 0)
        prog = ctx.program(
            "hatch",
            {
                "LAYERS": len(p.directions),
                "SURFACE": ["planes", "folded", "cylinders", "spheres"].index(p.surface),
                "OCTAVES": octaves,
                "WOBBLE": p.wobble > 0,
                "AO_GUIDED": guided,
                "ALL_OBJECTS": not p.objects,
                "HALO": halo is not None,
            },
        )
        normals = np.zeros((4, 3), "f4")
        for i, d in enumerate(p.directions):
            normals[i] = np.asarray(d) / np.linalg.norm(d)
        mask = np.zeros(8, "u4")
        for i in p.objects or range(1, 256):
            mask[i >> 5] |= np.uint32(1 << (i & 31))
        # read through sampler objects: the G-buffer, AO and halo belong to other nodes
        bindings = [(0, gbuffer.position, "linear")]
        if guided:
            bindings.append((1, ao.texture, "linear"))
        if halo is not None:
            bindings.append((2, halo.texture, "linear"))
        region = gbuffer.region_of(p.objects)
        with ExitStack() as stack:
            state = stack.enter_context(ctx.scratch(size, 4, "f1")) if strokes else None
            stack.enter_context(ctx.target([ink] + ([state] if strokes else []), clear=(0.0, 0.0, 0.0, 0.0)))
            stack.enter_context(ctx.gpu.sampling(*bindings))
            spacing, blend = self.spacing_mm(cam)
            growth = -1.0 if blend < 0 else growth_for_fraction(blend)
            ctx.gpu.set_uniforms(
                prog,
                t_position=0,
                t_ao=1,
                t_halo=2,
                u_halo_thin=p.halo_thin,
                u_halo_fade=p.halo_fade,
                u_size=(float(size[0]), float(size[1])),
                u_spacing=spacing,
                u_blend=growth,
                u_grow=GROW_PERIOD * spacing,
                u_grow_taper=max(TAPER_WIDTHS * p.width * cam.pixel_scale / cam.px_per_mm, 1e-6),
                u_end_taper=p.taper,
                u_center=tuple(float(x) for x in cam.center),
                u_wobble=p.wobble * self.reference_spacing_mm(cam),
                u_wobble_scale=p.wobble_scale,
                u_offset=p.offset,
                u_radius=p.width * cam.pixel_scale,
                u_normals=normals.tobytes(),
                u_lit=p.lit,
                u_step=p.step,
                u_dark=p.dark,
                u_dark_gain=p.dark_gain,
                u_objects=mask.tobytes(),
                u_hysteresis=p.hysteresis if guided and strokes else 0.0,
                # a supersampled frame is resolved: there, area coverage (not all or
                # nothing per framebuffer pixel) keeps thin lines whole at output size;
                # analytic anti-aliasing (2) draws each line's exact area in the pixel's
                # square at any factor (shaders/hatch.glsl, square_band)
                u_smooth=2.0 if ctx.frame.antialias == "analytic" else 1.0 if ctx.frame.ssaa > 1 else 0.0,
            )
            # background and unselected objects get no ink: only the selected objects' region is shaded
            ctx.gpu.draw_fullscreen(prog, region)
            if strokes:
                self._strokes(ctx, ink, state, region, size, p.min_length * p.width * cam.pixel_scale, len(p.directions))
        return {"ink": TextureData(ink, cam, display="ink", region=region)}

    def screen_margin(self, camera) -> float:
        p = self.params
        # a stroke reaching a tile's core from its edge is at least the margin long, so
        # the minimum length judges it the same in the tile as in the whole frame
        return p.width * camera.pixel_scale / 0.97449536 * (1.0 + p.dark_gain) + 2.0 + p.min_length * p.width * camera.pixel_scale

    @staticmethod
    def _strokes(ctx, ink, state, region, size, min_px: float, layers: int) -> None:
        """Hysteresis along the lines and the minimum stroke length, on the CPU.

        Per layer, the connected line pixels (8-neighbours) of the candidates the shader
        marked form strokes; a stroke is drawn when the occlusion selects it surely
        somewhere along it (so it keeps going through the band around the threshold) and
        its extent (the diagonal of its bounding box) is at least ``min_px``.  A stroke
        that touches the frame's edge continues beyond it (or in the next tile): it is
        kept.  A pixel stays inked when any layer keeps a stroke through it.

        Only the candidates' states are read back; past the labelling, the work is on
        the line pixels alone (a few per cent of the box), and the pixels of dropped
        strokes are set back to no ink on the GPU (``hatch_erase``), the rest of the ink
        untouched: the same image as reading the ink back and writing it again, at under
        half the CPU time (fig11b_print at 2048x2048: 73 -> 32 ms, and the 11 ms write
        of the box a point draw of the ~5 000 pixels dropped)."""
        import moderngl  # a frame needs GL; listing and validating nodes do not

        w, h = size
        x0, y0, x1, y1 = region if region is not None else (0, 0, w, h)
        if x1 <= x0 or y1 <= y0:
            return
        marks = ctx.gpu.read_texture(state, (x0, y0, x1, y1))
        rows, cols = marks.shape[:2]
        kept, dropped = np.zeros(rows * cols, bool), []
        for k in range(layers):
            mark = np.ascontiguousarray(marks[..., k]).ravel()
            line = mark > 0
            if not line.any():
                continue
            labels, n = ndimage.label(line.reshape(rows, cols), structure=_EIGHT)
            at = np.flatnonzero(line)
            lab = labels.ravel()[at]
            keep = np.zeros(n + 1, bool)
            keep[lab[mark[at] > 192]] = True
            # the box's rows top first: GL row y1 - 1 is row 0
            r, c = np.divmod(at, cols)
            if min_px > 0:
                lo_r, hi_r = np.full(n + 1, rows), np.full(n + 1, -1)
                lo_c, hi_c = np.full(n + 1, cols), np.full(n + 1, -1)
                np.minimum.at(lo_r, lab, r)
                np.maximum.at(hi_r, lab, r)
                np.minimum.at(lo_c, lab, c)
                np.maximum.at(hi_c, lab, c)
                keep &= np.hypot(hi_r - lo_r + 1, hi_c - lo_c + 1) >= min_px
            edge = np.zeros(len(at), bool)
            if y1 == h:
                edge |= r == 0
            if y0 == 0:
                edge |= r == rows - 1
            if x0 == 0:
                edge |= c == 0
            if x1 == w:
                edge |= c == cols - 1
            keep[lab[edge]] = True
            keep[0] = False
            on = keep[lab]
            kept[at[on]] = True
            dropped.append(at[~on])
        gone = np.concatenate(dropped) if dropped else np.zeros(0, np.int64)
        gone = gone[~kept[gone]]
        if not len(gone):
            return
        r, c = np.divmod(gone, cols)
        pixels = np.column_stack([x0 + c, y1 - 1 - r]).astype("f4")
        prog = ctx.program("hatch_erase")
        vbo = ctx.ctx.buffer(pixels.tobytes())
        vao = ctx.ctx.vertex_array(prog, [(vbo, "2f", "a_pixel")])
        try:
            with ctx.target([ink]):
                ctx.ctx.disable(moderngl.BLEND)
                ctx.gpu.set_uniforms(prog, u_size=(float(w), float(h)))
                vao.render(moderngl.POINTS, vertices=len(pixels))
        finally:
            vao.release()
            vbo.release()

    def reference_spacing_mm(self, cam) -> float:
        """``spacing`` in mm at zoom 1: the same at every zoom, view and eye of the frame.

        From the camera's depth range, which spans the scene's bounding sphere (1.05 of
        its radius either side of the centre) whatever the zoom, and the frame's shorter
        side, which zoom 1 fits to that sphere."""
        fw, fh = cam.frame_size or cam.size
        half_short = min(fw, fh) / 2.0
        return self.params.spacing * cam.pixel_scale * (0.5 * (cam.far - cam.near)) / half_short

    def spacing_mm(self, cam) -> tuple[float, float]:
        """World spacing ``d`` of the coarse line family and the half-family's drawn fraction.

        ``continuous``: ``d`` keeps ``spacing`` output pixels at the scene centre, and
        there is no half-family (-1).  ``octaves``: ``d`` is the power of two (mm) at or
        above that, and ``u - 1`` of the half-family's length is drawn,
        ``u = d / d_continuous`` in [1, 2): on screen the coarse lines are ``u`` times the
        spacing apart, so the expected tone is ``(1 + (u - 1)) / u`` of the target: exact.
        """
        d = self.params.spacing * cam.pixel_scale / cam.px_per_mm
        if self.params.zoom_adapt == "continuous":
            return d, -1.0
        coarse = 2.0 ** math.ceil(math.log2(d))
        return coarse, coarse / d - 1.0
