"""`Stipple`: gray matter on the cut faces stippled with recursive Wang tiles (paper §3.3)."""
from __future__ import annotations

import math
import time
from typing import Literal

import numpy as np
from pydantic import Field

from inkgraph.errors import ParamError
from inkgraph.node import Input, Node, NodeParams, Output
from inkgraph.ports import Camera, PlanesData, TextureData

from .plane_mask import gray_code

from .wang_tiles import select_points, select_points_cached, tile_set, tiling_salt

__all__ = ["Stipple", "stipple_points"]

TILE_MM = 128.0        # side of a level-0 Wang tile on the virtual plane, mm: finer detail comes
                       # from the recursion, and at least one point per tile must be sparse enough
MAX_DOTS = 4_000_000   # per frame; beyond this the parameters are surely a mistake
#: Take the Wang-tile selection from chunks of each plane cached in the derived-data
#: cache (`select_points_cached`): an orbit or a pan re-selects nothing.  False runs
#: `select_points` for every frame (benchmarks and tests compare the two).
CACHE_SELECTION = True
#: Draw only the dots that cover a pixel of their plane (`_touching`, with the mask read
#: back): the same image from a seventh of the dots in fig. 1.  False draws every dot
#: selected (benchmarks compare the two).
CULL_DOTS = True


def stipple_points(camera: Camera, planes: PlanesData, tone: float, dot_size: float, seed: int, mask: np.ndarray | None = None,
                   mask_origin: tuple[int, int] = (0, 0), anchoring: str = "screen", cached: bool | None = None) -> list[np.ndarray]:
    """The stipple centres of each plane in framebuffer pixels (GL: origin bottom left).

    Per plane, a virtual plane facing the viewer is placed through the cutting plane's
    point and tiled with recursive Wang tiles of `TILE_MM` (paper §3.3: placement in
    2D, no perspective distortion of spacing or dots).  The tiles in view and the
    recursion depth follow from the zoom; points are taken in rank order until the
    density gives ``tone`` with dots of ``dot_size`` output pixels.  With ``mask``
    (the plane mask's labels, ``(H, W)`` uint8, GL row order: bottom row first), no
    time is spent on tiles far from a plane's gray matter; the dots that can land
    there are the same.  ``mask`` may be a crop of the frame (everything outside it
    free of gray matter) whose lower-left pixel is ``mask_origin``, a multiple of
    `_BlockCover.BLOCK`.

    ``anchoring='plane'``: the tiles lie in the cutting plane itself (its own 2D axes,
    `plane_axes`), and the dots are projected with it, so they stay on the gray matter
    as the view turns; the density follows the plane's foreshortening point by point
    (each dot is shown while its density time is below the one that gives ``tone`` on
    screen where it lands), so the tone on screen is the same and zooming in still
    only adds dots.

    ``cached`` (default `CACHE_SELECTION`): the tiles' points come from
    `select_points_cached`, the same dots wherever ``mask`` has gray matter.

    Returns
    -------
    list of (M_k, 2) float64 ndarray
        One array per plane (empty where its point is behind the camera).
    """
    w, h = camera.size
    radius = dot_size * camera.pixel_scale / 2.0
    density_px = tone / (math.pi * radius * radius)   # dots per framebuffer pixel
    if density_px * w * h > MAX_DOTS:
        raise ParamError(
            f"tone {tone} with dot_size {dot_size} needs about {int(density_px * w * h)} dots on a {w}x{h} frame; "
            f"at most {MAX_DOTS} are drawn: raise dot_size or lower tone"
        )
    ts = tile_set(seed)
    select = select_points_cached if (CACHE_SELECTION if cached is None else cached) else select_points
    out = []
    for k, (point, normal) in enumerate(planes.planes):
        if anchoring == "plane":
            cover = None if mask is None else _BlockCover(mask == gray_code(k), -mask_origin[0], -mask_origin[1], 1.0)
            out.append(_plane_points(camera, ts, point, normal, density_px, radius, tiling_salt(seed, k), cover, select))
            continue
        anchor = _anchor(camera, point, normal)
        if anchor is None:
            out.append(np.zeros((0, 2)))
            continue
        (ax, ay), px_per_mm = anchor
        tile_px = TILE_MM * px_per_mm
        m = radius + 1.0   # dots just outside the frame reach into it
        rect = ((-m - ax) / tile_px, (-m - ay) / tile_px, (w + m - ax) / tile_px, (h + m - ay) / tile_px)
        tau = ts.tau_for_density(density_px * tile_px * tile_px)
        where = None if mask is None else _BlockCover(mask == gray_code(k), ax - mask_origin[0], ay - mask_origin[1], tile_px)
        pts, _ = select(ts, rect, tau, tiling_salt(seed, k), where)
        out.append(np.column_stack([ax + pts[:, 0] * tile_px, ay + pts[:, 1] * tile_px]))
    return out


def plane_axes(normal) -> tuple[np.ndarray, np.ndarray]:
    """The plane's own 2D axes (unit, orthogonal to ``normal`` and to each other): the
    world axis least along the normal, crossed with it, and the normal crossed with that."""
    n = np.asarray(normal, float)
    n = n / np.linalg.norm(n)
    e = np.eye(3)[int(np.argmin(np.abs(n)))]
    u = np.cross(n, e)
    u /= np.linalg.norm(u)
    return u, np.cross(n, u)


def project(camera: Camera, world: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """World points ``(N, 3)`` to framebuffer pixels ``(N, 2)`` (GL, origin bottom left) and eye depths."""
    w, h = camera.size
    hom = np.column_stack([world, np.ones(len(world))])
    eye = hom @ camera.view.T
    clip = eye @ camera.proj.T
    ndc = clip[:, :2] / clip[:, 3:4]
    return np.column_stack([(ndc[:, 0] + 1) * w / 2.0, (ndc[:, 1] + 1) * h / 2.0]), -eye[:, 2]


def _frustum_on_plane(camera: Camera, point, normal, margin_px: float) -> np.ndarray:
    """Where the view frustum (widened by ``margin_px``) cuts the plane: polygon vertices, world."""
    w, h = camera.size
    mx, my = 1.0 + 2.0 * margin_px / w, 1.0 + 2.0 * margin_px / h
    inv = np.linalg.inv(camera.proj @ camera.view)
    corners = []
    for z in (-1.0, 1.0):
        for y in (-my, my):
            for x in (-mx, mx):
                c = inv @ np.array([x, y, z, 1.0])
                corners.append(c[:3] / c[3])
    c = np.array(corners)   # index bits: x, y, z
    n = np.asarray(normal, float)
    side = (c - np.asarray(point, float)) @ n
    hits = []
    for a in range(8):
        for bit in (1, 2, 4):
            b = a | bit
            if b == a:
                continue
            sa, sb = side[a], side[b]
            if sa == 0.0:
                hits.append(c[a])
            elif sa * sb < 0:
                hits.append(c[a] + (c[b] - c[a]) * (sa / (sa - sb)))
    return np.array(hits).reshape(-1, 3)


def _plane_points(camera: Camera, ts, point, normal, density_px: float, radius: float, salt: int, cover,
                  select=select_points) -> np.ndarray:
    """Plane anchoring: dots from Wang tiles in the plane's own coordinates, projected."""
    o = np.asarray(point, float)
    u, v = plane_axes(normal)
    hits = _frustum_on_plane(camera, o, normal, radius + 1.0)
    if len(hits) < 3:
        return np.zeros((0, 2))
    uv = np.column_stack([(hits - o) @ u, (hits - o) @ v]) / TILE_MM
    rect = (*uv.min(axis=0), *uv.max(axis=0))

    def world(t: np.ndarray) -> np.ndarray:
        return o + np.outer(t[:, 0], u * TILE_MM) + np.outer(t[:, 1], v * TILE_MM)

    def screen_area(t: np.ndarray) -> np.ndarray:
        """Framebuffer px^2 per level-0 tile^2 at plane points ``t`` (tile units)."""
        e = 1e-4
        p0, _ = project(camera, world(t))
        pu, _ = project(camera, world(t + (e, 0.0)))
        pv, _ = project(camera, world(t + (0.0, e)))
        du, dv = (pu - p0) / e, (pv - p0) / e
        return np.abs(du[:, 0] * dv[:, 1] - du[:, 1] * dv[:, 0])

    # the densest place the dots can land sets how far down the recursion goes: the
    # polygon's vertices (perspective is densest at its ends) and a grid over it
    gx, gy = np.meshgrid(np.linspace(rect[0], rect[2], 9), np.linspace(rect[1], rect[3], 9))
    probe = np.concatenate([uv, np.column_stack([gx.ravel(), gy.ravel()])])
    _, depth = project(camera, world(probe))
    if not camera.orthographic:
        probe = probe[depth > camera.near]
    if len(probe) == 0:
        return np.zeros((0, 2))
    area = screen_area(probe)
    if cover is not None:
        where = _PlaneCover(cover, camera, world)
    else:
        where = None
    tau_star = ts.tau_for_density(density_px * float(area.max()) * 1.05)
    if density_px * float(np.abs(uv.max(0) - uv.min(0)).prod()) * float(area.max()) > 4 * MAX_DOTS:
        # the plane runs off towards the camera: no further than the scene's far reach
        tau_star = ts.tau_for_density(density_px * float(np.median(area)) * 4.0)
    pts, tau = select(ts, rect, tau_star, salt, where)
    if len(pts) == 0:
        return np.zeros((0, 2))
    xy, depth = project(camera, world(pts))
    keep = tau <= ts.taus_for_density(density_px * screen_area(pts))
    if not camera.orthographic:
        keep &= depth > camera.near
    w, h = camera.size
    m = radius + 1.0
    keep &= (xy[:, 0] > -m) & (xy[:, 0] < w + m) & (xy[:, 1] > -m) & (xy[:, 1] < h + m)
    return xy[keep]


class _PlaneCover:
    """`select_points`' ``where`` for plane anchoring: a tile rectangle's screen
    bounding box (all of the frame where a corner is behind the eye) on a `_BlockCover`
    of framebuffer pixels."""

    def __init__(self, cover: "_BlockCover", camera: Camera, world):
        self.cover, self.camera, self.world = cover, camera, world

    def __call__(self, x0, y0, x1, y1) -> np.ndarray:
        x0, y0, x1, y1 = (np.asarray(a, float) for a in (x0, y0, x1, y1))
        n = len(x0)
        corners = np.concatenate([np.column_stack([x0, y0]), np.column_stack([x1, y0]), np.column_stack([x0, y1]), np.column_stack([x1, y1])])
        xy, depth = project(self.camera, self.world(corners))
        xy, depth = xy.reshape(4, n, 2), depth.reshape(4, n)
        lo, hi = xy.min(axis=0), xy.max(axis=0)
        if not self.camera.orthographic:
            behind = (depth <= self.camera.near).any(axis=0)
            w, h = self.camera.size
            lo[behind] = (0.0, 0.0)
            hi[behind] = (w, h)
        return self.cover(lo[:, 0], lo[:, 1], hi[:, 0], hi[:, 1])


class _BlockCover:
    """Whether a rectangle (level-0 tile units) touches any pixel of a boolean mask.

    The mask is reduced to blocks of ``block`` (default `BLOCK`) pixels a side and
    queried through a summed-area table, a handful of array operations for all tiles of
    a level at once.
    """

    BLOCK = 8

    def __init__(self, on: np.ndarray, ax: float, ay: float, tile_px: float, block: int | None = None):
        b = self.block = int(block or self.BLOCK)
        h, w = on.shape
        hb, wb = -(-h // b), -(-w // b)
        padded = np.zeros((hb * b, wb * b), bool)
        padded[:h, :w] = on
        blocks = padded.reshape(hb, b, wb, b).any(axis=(1, 3))
        self.sat = np.zeros((hb + 1, wb + 1), np.int64)
        self.sat[1:, 1:] = blocks.cumsum(0).cumsum(1)
        self.ax, self.ay, self.tile_px, self.shape = ax, ay, tile_px, (hb, wb)

    def __call__(self, x0, y0, x1, y1) -> np.ndarray:
        b, hb, wb = self.block, *self.shape
        bx0 = np.clip(np.floor((self.ax + x0 * self.tile_px) / b), 0, wb).astype(np.int64)
        bx1 = np.clip(np.ceil((self.ax + x1 * self.tile_px) / b), 0, wb).astype(np.int64)
        by0 = np.clip(np.floor((self.ay + y0 * self.tile_px) / b), 0, hb).astype(np.int64)
        by1 = np.clip(np.ceil((self.ay + y1 * self.tile_px) / b), 0, hb).astype(np.int64)
        s = self.sat
        return (s[by1, bx1] - s[by0, bx1] - s[by1, bx0] + s[by0, bx0]) > 0


def _anchor(camera: Camera, point, normal):
    """Where the virtual plane's origin projects (GL pixels) and its pixels per mm there.

    The plane's own point, or the point of the plane nearest the scene centre when the
    former is behind the camera.
    """
    w, h = camera.size
    for p in (np.asarray(point, float), camera.center - normal * float(np.dot(camera.center - point, normal))):
        eye = camera.view @ np.append(p, 1.0)
        depth = -eye[2]
        if not camera.orthographic and depth <= camera.near * 0.5:
            continue
        clip = camera.proj @ eye
        ndc = clip[:2] / clip[3]
        scale = camera.proj[0, 0] * w / 2.0
        if not camera.orthographic:
            scale /= depth
        return ((ndc[0] + 1) * w / 2.0, (ndc[1] + 1) * h / 2.0), float(scale)
    return None


class Stipple(Node):
    """Stipple each plane's gray matter with zoom-coherent blue noise (recursive Wang tiles).

    The dots are GL points of ``dot_size`` output pixels (scaled by supersampling and
    DPI, like the hatching's width: print uses smaller dots at a higher resolution,
    paper §3.5) whose number keeps the ink coverage at ``tone`` at any zoom.  Zooming
    in keeps every dot where it is on the plane and adds new ones between them.  On
    the GPU, each dot is drawn only where the mask holds its plane's gray id (the
    paper's stencil test).  The same ``seed`` gives the same dots every run.
    ``anchoring='plane'`` places the dots in the cutting plane itself rather than on
    the paper's screen-parallel plane, so they stay on the gray matter as the view turns
    (`inkgraph animate` turntables use it unless the graph says otherwise).
    """

    category = "Stylisation"
    view_dependent = True
    inputs = {
        "planes": Input("Planes"),
        "mask": Input("Mask", description="PlaneMask's mask: dots land only on their own plane's gray matter."),
    }
    outputs = {"ink": Output("Mask", "Ink coverage, R8: 1 = ink.")}

    class Params(NodeParams):
        tone: float = Field(0.2, ge=0.01, le=0.6, description="Ink coverage of the stippled gray matter, 0..1.")
        dot_size: float = Field(2.0, ge=0.5, le=32, description="Dot diameter in output pixels at 96 dpi.")
        seed: int = Field(1, ge=0, le=2**31 - 1, description="Builds the Wang tile set (cached); another seed, other dots.")
        cull: bool = Field(True, description="Read the mask back to skip tiles far from gray matter (same dots, less CPU time).")
        anchoring: Literal["screen", "plane"] = Field("screen", description="Dots on a screen-parallel plane through the plane's point (the paper's, best for stills), or in the cutting plane itself, projected with it, so they stay on the gray matter as the view turns (animations, stereo).")

    def run(self, ctx, planes, mask):
        p = self.params
        cam = mask.camera or ctx.camera
        size = cam.size
        t0 = time.perf_counter()
        # the mask read back (bottom row first) lets the CPU skip tiles far from gray
        # matter; only its region can hold any (from a block boundary, as if uncropped)
        labels, origin = None, (0, 0)
        if p.cull:
            b = _BlockCover.BLOCK
            region = mask.region
            if region is not None:
                region = (region[0] // b * b, region[1] // b * b, region[2], region[3])
                origin = region[:2]
            labels = ctx.gpu.read_texture(mask.texture, region)[::-1, :, 0]
        t1 = time.perf_counter()
        points = stipple_points(cam, planes, p.tone, p.dot_size, p.seed, labels, origin, p.anchoring)
        diameter = p.dot_size * cam.pixel_scale
        selected = sum(len(a) for a in points)
        if labels is not None and CULL_DOTS:
            points = [_touching(a, labels == gray_code(k), origin, diameter) for k, a in enumerate(points)]
        n = sum(len(a) for a in points)
        #: what the last run did: for benchmarks and the editor's status line
        self.last_run = {"readback_s": t1 - t0, "generate_s": time.perf_counter() - t1, "dots": n, "selected": selected}
        ink = ctx.texture(size, 1, "f1")
        with ctx.target([ink], clear=(0.0, 0.0, 0.0, 0.0)):
            draw_dots(ctx, points, mask.texture, size, diameter)
        # each dot is kept only on its plane's gray matter, inside the mask's region
        return {"ink": TextureData(ink, cam, display="ink", region=mask.region)}


#: `_touching`'s blocks, framebuffer px a side: a dot is drawn when a block its GL point
#: reaches holds a pixel of its plane (a few dots more than a pixel-exact test, each of
#: which draws nothing, for a summed-area table of a sixteenth of the pixels: numpy's
#: running sum down the rows of a 2048x2048 print's mask took 35 ms of Stipple's frame)
TOUCH_BLOCK = 4


def _touching(points: np.ndarray, on: np.ndarray, origin: tuple[int, int], diameter: float) -> np.ndarray:
    """The dots whose GL point (``diameter + 2`` px square, as `draw_dots` draws it)
    reaches a `TOUCH_BLOCK` block holding a pixel of ``on``, their plane's pixels of the
    mask (bottom row first, its lower left pixel at ``origin``; nothing of the plane
    outside it).

    The others would draw nothing (the shader keeps a dot's fragments only on its
    plane): leaving them out changes no pixel.  The tiles' mask cover keeps every dot
    within one and a half tiles of gray matter, so in fig. 1's preview frames at 468x444
    only about one dot in seven is left to draw (2 005 of 14 398).
    """
    if len(points) == 0:
        return points
    cover = _BlockCover(on, -float(origin[0]), -float(origin[1]), 1.0, block=TOUCH_BLOCK)
    half = diameter / 2.0 + 2.0      # the point's half side (diameter + 2) / 2, and a pixel to spare
    x, y = points[:, 0], points[:, 1]
    return points[cover(x - half, y - half, x + half, y + half)]


def draw_dots(ctx, points, mask, size, diameter: float) -> None:
    """Draw stipple dots into the bound target, each kept only on its own plane's pixels.

    Parameters
    ----------
    ctx : RunContext
    points : list of (N_k, 2) ndarray
        Framebuffer positions of plane k's dots (`stipple_points`, `halftone_points`).
    mask : moderngl.Texture
        PlaneMask's labels (a plane's pixels hold its `gray_code`).
    size : (int, int)
        The target's size, framebuffer pixels.
    diameter : float
        Dot diameter, framebuffer pixels.  Overlapping dots take the larger coverage
        instead of adding up past full ink.
    """
    import moderngl  # a frame needs GL; listing and validating nodes do not

    n = sum(len(a) for a in points)
    if not n:
        return
    data = np.zeros((n, 3), "f4")
    i = 0
    for k, a in enumerate(points):
        data[i : i + len(a), :2] = a
        data[i : i + len(a), 2] = gray_code(k)
        i += len(a)
    prog = ctx.program("stipple")
    vbo = ctx.ctx.buffer(data.tobytes())
    vao = ctx.ctx.vertex_array(prog, [(vbo, "2f 1f", "a_position", "a_code")])
    try:
        mask.use(0)
        ctx.gpu.set_uniforms(prog, t_mask=0, u_size=(float(size[0]), float(size[1])), u_diameter=float(diameter))
        ctx.ctx.enable(moderngl.BLEND | moderngl.PROGRAM_POINT_SIZE)
        ctx.ctx.blend_equation = moderngl.MAX
        ctx.ctx.blend_func = moderngl.ONE, moderngl.ONE
        vao.render(moderngl.POINTS, vertices=n)
    finally:
        ctx.ctx.blend_equation = moderngl.FUNC_ADD
        ctx.ctx.blend_func = moderngl.DEFAULT_BLENDING
        ctx.ctx.disable(moderngl.BLEND | moderngl.PROGRAM_POINT_SIZE)
        vao.release()
        vbo.release()
