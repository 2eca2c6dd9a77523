"""The built-in nodes' marks as geometry, for the vector writers (issue 17).

One function per mark-drawing technique, registered by node type with
`inkgraph.vector.compose.register_marks` (see there for the protocol).  Each draws
the same marks as its node's raster pass, from the same inputs and buffers:

- `composite_marks`: Composite's paint order (paper §3.4): context layers, the cut
  faces in paper colour, the ink on the cuts, the fibers on top; colours by style.
- `fiber_marks`: FiberRender's lines with depth-dependent halos (paper §3.4).
- `stipple_marks`: Stipple's dots, the very points the raster draws (paper §3.3).
- `hatch_marks`: HatchLayer's lines (`nodes._hatch_curves`, paper §3.2.2).
"""
from __future__ import annotations

import dataclasses
import types

import numpy as np

from inkgraph.values import StrokeGroup

from ._hatch_curves import hatch_curves

__all__ = ["composite_marks", "fiber_marks", "stipple_marks", "hatch_marks", "register_all"]


def _read(gpu, value, channel=0) -> np.ndarray:
    a = gpu.read_texture(value.texture)[..., channel].astype(np.float32)
    return a / 255.0 if value.dtype == "f1" else a


# --------------------------------------------------------------------- Composite
def composite_marks(node, gpu, port, inputs, outputs, marks_of, **context):
    """Composite's marks in its paint order, coloured by its style (ink, paper, fiber ink)."""
    p = node.params
    groups: list[StrokeGroup] = []
    for layer in inputs.get("layers") or []:
        groups += marks_of(layer)
    cut = inputs.get("cut")
    if cut is not None:
        # the cut faces are painted in paper over the layers: their outlines, filled
        groups += [g for g in marks_of(cut, threshold=0.5 / 255.0, paint="paper")]
    for ink in inputs.get("cut_ink") or []:
        groups += marks_of(ink)
    fibers = inputs.get("fibers")
    if fibers is not None:
        gbuffer, fiber_depth = inputs.get("gbuffer"), inputs.get("fiber_depth")
        surface = None
        if p.mode == "depth_sorted" and gbuffer is not None and fiber_depth is not None:
            surface = gpu.read_texture(gbuffer.normal)[..., 3].astype(np.float32)   # eye depth, 0 = none
        groups += marks_of(fibers, surface_depth=surface)
    ink = node.context_ink()
    paper = np.asarray(p.paper, float)
    if p.style == "print":   # pure black and white: fibers and a graded mask's dark bands are ink, light bands go
        groups = [g for g in groups if g.coverage >= 0.5 or g.paint == "fiber_ink"]
        for g in groups:
            g.coverage = 1.0
    for g in groups:
        if g.color is not None:
            continue
        if g.paint == "paper":
            g.color = tuple(p.paper)
        else:
            c = np.asarray(p.fiber_ink if g.paint == "fiber_ink" else ink, float)
            g.color = tuple(float(x) for x in paper + (c - paper) * g.coverage)
    return groups


# --------------------------------------------------------------------- FiberRender
def _project(cam, points: np.ndarray):
    """World points to framebuffer pixels (origin top left) and eye depth; w > 0 flags."""
    p = np.c_[points.astype(np.float64), np.ones(len(points))]
    eye = p @ cam.view.T
    clip = eye @ cam.proj.T
    w = clip[:, 3]
    front = w > 1e-9
    ww = np.where(front, w, 1.0)
    W, H = cam.size
    x = (clip[:, 0] / ww * 0.5 + 0.5) * W
    y = H - (clip[:, 1] / ww * 0.5 + 0.5) * H
    return np.stack([x, y], axis=1), -eye[:, 2], front


def _visible(xy: np.ndarray, depth: np.ndarray, surface: np.ndarray | None) -> np.ndarray:
    """``lib/fiber_visibility.glsl`` at points: no surface there, or the fiber nearer."""
    if surface is None:
        return np.ones(len(xy), bool)
    H, W = surface.shape
    c = np.clip(np.floor(xy[:, 0]).astype(np.int64), 0, W - 1)
    r = np.clip(np.floor(xy[:, 1]).astype(np.int64), 0, H - 1)
    s = surface[r, c]
    return (s <= 0.0) | (depth <= s)


#: Depth slabs per halo depth: a line's halo cuts a gap as wide as the raster's into lines
#: 1, 2 .. HALO_TIERS slabs behind it (the whole strip from HALO_TIERS slabs on).
HALO_TIERS = 3


def fiber_marks(node, gpu, port, inputs, outputs, marks_of, surface_depth=None, **context):
    """FiberRender's lines: depth slabs far to near, each slab's cores after the halos that cut it.

    The raster pushes a halo's depth back with the distance from its core, so a line
    cuts a gap into a line ``D`` mm behind it as wide as its core plus the fraction
    ``D / halo_depth`` of its halo, and none into lines at its own depth (paper §3.4).
    Here the lines are sorted into slabs of ``halo_depth / HALO_TIERS`` and painted back
    to front; right before a slab's cores come the halos of the nearer slabs at the
    width of the gap each cuts into it, so they cover it and what lies behind it, and
    nothing of the slabs painted later: lines at one depth stay dark where they bundle.  Widths follow the raster's depth cue at the slab's
    depth; lines hidden behind surfaces (``surface_depth``, eye depth top row first)
    are cut where the composite hides them.
    """
    if port not in ("fibers", None):
        return []
    sl = inputs["streamlines"]
    cam = outputs["fibers"].camera
    p = node.params
    if sl is None or not sl.n_segments:
        return []
    xy, depth, front = _project(cam, np.asarray(sl.points))
    vis = front & _visible(xy, depth, surface_depth)
    n = len(xy)
    # segments: consecutive points of one streamline
    starts = np.asarray(sl.offsets, np.int64)
    lengths = np.asarray(sl.lengths, np.int64)
    last = np.zeros(n, bool)
    last[(starts + lengths - 1)[lengths > 0]] = True
    i0 = np.flatnonzero(~last[:-1]) if n > 1 else np.zeros(0, np.int64)
    i0 = i0[~last[i0]]
    ok = vis[i0] & vis[i0 + 1]
    seg_depth = 0.5 * (depth[i0] + depth[i0 + 1])
    # each bundle's style (FiberRender.styles: width, core, halo, gray by bundle and emphasis)
    styles = _styles(node, sl)
    if len(styles) > 1 and sl.bundle is not None:
        seg_style = np.repeat(np.asarray(sl.bundle, np.int64), lengths)[i0]
    else:
        seg_style = np.zeros(len(i0), np.int64)
    near, far = cam.near, cam.far
    tiers = HALO_TIERS
    halo_mm = max(st.halo_depth for st in styles)
    slab_mm = halo_mm / tiers if halo_mm > 0 else (far - near + 1.0)
    slab = np.floor((seg_depth - near) / slab_mm).astype(np.int64)
    i0, slab, seg_style = i0[ok], slab[ok], seg_style[ok]
    if not len(i0):
        return []
    # runs: consecutive segments of one streamline in one slab (one streamline, one bundle)
    brk = np.ones(len(i0), bool)
    brk[1:] = (i0[1:] != i0[:-1] + 1) | (slab[1:] != slab[:-1])
    run_first = i0[brk]
    run_last = np.append(i0[np.flatnonzero(brk)[1:] - 1], i0[-1]) + 1
    run_slab, run_style = slab[brk], seg_style[brk]
    slabs = np.unique(run_slab)[::-1]   # far to near
    lines, width, in_slab = {}, {}, {}
    for sb in slabs:
        in_slab[sb] = []
        d = near + (sb + 0.5) * slab_mm
        cue = 1.0 - p.depth_cue * min(max((d - near) / max(far - near, 1e-6), 0.0), 1.0)
        for j in np.unique(run_style[run_slab == sb]):
            sel = np.flatnonzero((run_slab == sb) & (run_style == j))
            # one geometry per slab and style, shared by its core and its halos (a writer may store it once)
            lines[sb, j] = StrokeGroup.from_polylines("", "lines", [xy[a : b + 1] for a, b in zip(run_first[sel], run_last[sel])], 1.0)
            width[sb, j] = styles[j].width * cam.pixel_scale * cue
            in_slab[sb].append(int(j))
    groups = []
    emitted = set()
    for sb in slabs:
        d = near + (sb + 0.5) * slab_mm
        # slab t's halo at tier m is as wide as the raster's gap in lines m slabs behind it
        # (m = tiers: the whole strip); it must cover the slabs from t + m back, all painted
        # by now, and none nearer: it is due before the first slab s < t + m
        for t in slabs[(slabs <= sb) & (slabs > sb - tiers)][::-1]:
            for j in in_slab[t]:
                st = styles[j]
                if st.halo_depth <= 0 or st.core >= 1:
                    continue
                for m in range(tiers, 0, -1):
                    if t + m > sb and (t, j, m) not in emitted:
                        emitted.add((t, j, m))
                        gap = st.core + (1.0 - st.core) * min(1.0, m * slab_mm / st.halo_depth)
                        groups.append(dataclasses.replace(lines[t, j], width=width[t, j] * gap, paint="paper",
                                                          depth=near + (t + 0.5) * slab_mm))
        for j in in_slab[sb]:
            groups.append(dataclasses.replace(lines[sb, j], width=width[sb, j] * styles[j].core, paint="fiber_ink", depth=d,
                                              coverage=1.0 - styles[j].gray))
    return groups


def _styles(node, sl):
    """The style of each bundle (`FiberRender.styles`), or the node's own for all."""
    if hasattr(node, "styles") and sl.bundle is not None:
        return node.styles(sl.names)
    p = node.params
    return [types.SimpleNamespace(width=p.width, core=p.core, halo_depth=p.halo_depth, gray=getattr(p, "gray", 0.0))]


# --------------------------------------------------------------------- Stipple
def stipple_marks(node, gpu, port, inputs, outputs, marks_of, **context):
    """Stipple's dots: `stipple_points` of this frame, kept where the mask holds the dot's plane."""
    from .plane_mask import gray_code
    from .stipple import stipple_points

    p = node.params
    planes, mask = inputs["planes"], inputs["mask"]
    cam = mask.camera or outputs["ink"].camera
    labels_top = np.rint(_read(gpu, mask) * 255.0).astype(np.int64)   # top row first
    labels_gl = labels_top[::-1]
    W, H = cam.size
    pts = stipple_points(cam, planes, p.tone, p.dot_size, p.seed, labels_gl.astype(np.uint8))
    dots = []
    for k, a in enumerate(pts):
        if not len(a):
            continue
        c = np.floor(a[:, 0]).astype(np.int64)
        r = np.floor(a[:, 1]).astype(np.int64)
        inside = (c >= 0) & (c < W) & (r >= 0) & (r < H)
        a, c, r = a[inside], c[inside], r[inside]
        on = labels_gl[r, c] == gray_code(k)   # the raster's stencil test, at the dot's centre
        dots.append(np.stack([a[on, 0], H - a[on, 1]], axis=1))
    if not dots:
        return []
    return [StrokeGroup("", "dots", np.concatenate(dots), [0], p.dot_size * cam.pixel_scale, paint="ink")]


# --------------------------------------------------------------------- HatchLayer
def hatch_marks(node, gpu, port, inputs, outputs, marks_of, **context):
    """HatchLayer's lines (`nodes._hatch_curves.hatch_curves`) from its G-buffer, AO and halo."""
    gbuffer, ao, halo = inputs["gbuffer"], inputs.get("ao"), inputs.get("halo")
    p = node.params
    cam = gbuffer.camera
    position = gpu.read_texture(gbuffer.position).astype(np.float32)
    ao_a = _read(gpu, ao) if (ao is not None and p.ao_guided) else None
    halo_a = _read(gpu, halo) if halo is not None else None
    groups = hatch_curves(p, cam, position, ao_a, halo_a, node.spacing_mm(cam))
    for g in groups:
        g.layer = ""
    return groups


def register_all(register) -> None:
    """Register the built-in marks with ``register(type_name, fn)``."""
    register("Composite", composite_marks)
    register("FiberRender", fiber_marks)
    register("Stipple", stipple_marks)
    register("HatchLayer", hatch_marks)
