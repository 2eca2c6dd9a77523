"""Hatch lines as curves for the vector writers (issue 17): HatchLayer's marks.

The raster hatching (``shaders/hatch.glsl``, paper §3.2.2) inks a pixel when a plane
of a layer's family, ``d_p = P.N`` at multiples of the spacing, passes within the
line width of it on the visible surface.  The same lines as geometry are the level
curves ``d_p = k * spacing`` of the G-buffer's world positions: contoured here with
marching squares on the visible surface (``skimage.measure.find_contours``), they are
the planes' intersection curves with the surface meshes, already cut where a surface
is hidden, clipped or outside the frame.  They are cut further where the raster draws
nothing: off the selected objects, where the ambient occlusion puts the layer out
(``lit - k * step``), on the half-spacing family's cells that are not yet drawn
(octave zoom), and where a halo thins the line below half its width (the issue's
"shortened strokes").  Lines keep the constant width; the raster's widening in very
dark regions (``dark``) is not drawn.
"""
from __future__ import annotations

import numpy as np

from inkgraph.values import StrokeGroup

__all__ = ["hatch_curves", "ink_hash", "sample_bilinear"]

SURFACES = ("planes", "folded", "cylinders", "spheres")


def ink_hash(p: np.ndarray) -> np.ndarray:
    """``shaders/lib/noise.glsl``'s ``ink_hash`` of ``(..., 3)`` points, in float32 as on the GPU."""
    p = np.asarray(p, np.float32)
    p = p * np.float32(0.3183099) + np.array([0.71, 0.113, 0.419], np.float32)
    p = p - np.floor(p)
    p = p * np.float32(17.0)
    v = p[..., 0] * p[..., 1] * p[..., 2] * (p[..., 0] + p[..., 1] + p[..., 2])
    return v - np.floor(v)


def _ink_noise(x: np.ndarray) -> np.ndarray:
    """``ink_noise``: trilinear value noise in [-0.5, 0.5]."""
    i = np.floor(x)
    f = x - i
    f = f * f * (3.0 - 2.0 * f)
    c = {}
    for dx in (0, 1):
        for dy in (0, 1):
            for dz in (0, 1):
                c[dx, dy, dz] = ink_hash(i + np.array([dx, dy, dz], np.float32))
    fx, fy, fz = f[..., 0], f[..., 1], f[..., 2]
    lerp = lambda a, b, t: a + (b - a) * t   # noqa: E731
    n = lerp(lerp(lerp(c[0, 0, 0], c[1, 0, 0], fx), lerp(c[0, 1, 0], c[1, 1, 0], fx), fy),
             lerp(lerp(c[0, 0, 1], c[1, 0, 1], fx), lerp(c[0, 1, 1], c[1, 1, 1], fx), fy), fz)
    return n - 0.5


def sample_bilinear(image: np.ndarray, size: tuple[int, int]) -> np.ndarray:
    """A ``(h, w)`` texture sampled at the pixel centres of a ``size`` (W, H) frame, as GL's
    linear filter with clamping does (``texture(t, gl_FragCoord.xy / u_size)``)."""
    h, w = image.shape[:2]
    W, H = size
    if (w, h) == (W, H):
        return image.astype(np.float32)
    x = np.clip((np.arange(W) + 0.5) * w / W - 0.5, 0, w - 1)
    y = np.clip((np.arange(H) + 0.5) * h / H - 0.5, 0, h - 1)
    x0, y0 = np.floor(x).astype(int), np.floor(y).astype(int)
    x1, y1 = np.minimum(x0 + 1, w - 1), np.minimum(y0 + 1, h - 1)
    fx, fy = (x - x0)[None, :], (y - y0)[:, None]
    a = image.astype(np.float32)
    top = a[y0][:, x0] * (1 - fx) + a[y0][:, x1] * fx
    bot = a[y1][:, x0] * (1 - fx) + a[y1][:, x1] * fx
    return top * (1 - fy) + bot * fy


def _distance(pos: np.ndarray, n: np.ndarray, p, center: np.ndarray, spacing: float) -> np.ndarray:
    """``distance_to_origin`` of hatch.glsl for ``(..., 3)`` positions."""
    s = p.surface
    if s == "folded":
        d = np.abs(pos - center) @ n
    elif s == "cylinders":
        q = pos - center
        d = np.linalg.norm(q - (q @ n)[..., None] * n, axis=-1)
    elif s == "spheres":
        d = np.linalg.norm(pos - center, axis=-1)
    else:
        d = pos @ n
    if p.wobble > 0:
        d = d + p.wobble * spacing * _ink_noise((pos / p.wobble_scale).astype(np.float32))
    return d + p.offset


def _at(field: np.ndarray, rc: np.ndarray) -> np.ndarray:
    """Bilinear samples of an ``(H, W[, C])`` array at ``(N, 2)`` (row, col) positions."""
    h, w = field.shape[:2]
    r = np.clip(rc[:, 0], 0, h - 1)
    c = np.clip(rc[:, 1], 0, w - 1)
    r0, c0 = np.minimum(np.floor(r).astype(int), h - 2 if h > 1 else 0), np.minimum(np.floor(c).astype(int), w - 2 if w > 1 else 0)
    r1, c1 = np.minimum(r0 + 1, h - 1), np.minimum(c0 + 1, w - 1)
    fr, fc = r - r0, c - c0
    if field.ndim == 3:
        fr, fc = fr[:, None], fc[:, None]
    return ((field[r0, c0] * (1 - fc) + field[r0, c1] * fc) * (1 - fr)
            + (field[r1, c0] * (1 - fc) + field[r1, c1] * fc) * fr)


def _runs(rc: np.ndarray, keep: np.ndarray) -> list[np.ndarray]:
    """The pieces of a polyline where ``keep`` holds, each of two points or more."""
    if keep.all():
        return [rc]
    idx = np.flatnonzero(np.diff(np.concatenate([[0], keep.astype(np.int8), [0]])))
    return [rc[a:b] for a, b in zip(idx[::2], idx[1::2]) if b - a >= 2]


def hatch_curves(params, camera, position: np.ndarray, ao: np.ndarray | None = None, halo: np.ndarray | None = None,
                 spacing_mm: tuple[float, float] = (1.0, -1.0)) -> list[StrokeGroup]:
    """HatchLayer's lines as polylines, one group per layer (cutting-surface family).

    Parameters
    ----------
    params : HatchLayer.Params
    camera : Camera
        The G-buffer's camera (framebuffer size and pixel scale).
    position : (H, W, 4) float32 ndarray
        The G-buffer's world positions and object ids, top row first.
    ao : (h, w) float ndarray, optional
        Ambient occlusion 0..1 (1 lit), top row first, any resolution; None: every
        layer everywhere (as without an ``ao`` input or with ``ao_guided`` off).
    halo : (h, w) float ndarray, optional
        The halo's fiber fraction 0..1, top row first.
    spacing_mm : (float, float)
        `HatchLayer.spacing_mm`: the coarse family's world spacing and the drawn fraction
        of the half-spacing family (-1: none).

    Returns
    -------
    list of StrokeGroup
        Lines in framebuffer pixels (origin top left), ``paint="ink"``, layer "hatch",
        width the raster's line width.
    """
    from skimage.measure import find_contours

    p = params
    H, W = position.shape[:2]
    size = (W, H)
    pos = position[..., :3].astype(np.float32)
    ids = np.rint(position[..., 3]).astype(np.int64)
    valid = ids > 0
    if p.objects:
        valid &= np.isin(ids, p.objects)
    # the 2x2 cells that marching squares contours must lie on one object
    same = np.ones((H, W), bool)
    same[:, :-1] &= ids[:, :-1] == ids[:, 1:]
    same[:-1, :] &= ids[:-1, :] == ids[1:, :]
    valid &= same
    ao_f = sample_bilinear(ao, size) if ao is not None else None
    if halo is not None:
        thin = 1.0 - p.halo_thin * sample_bilinear(halo, size)
        fade = 1.0 - p.halo_fade * sample_bilinear(halo, size)
        valid &= (thin >= 0.5) & (fade > 0.0)   # thinned below half its width: the stroke stops
    spacing, blend = spacing_mm
    octaves = p.zoom_adapt == "octaves"
    unit = 0.5 * spacing if octaves else spacing
    center = np.asarray(camera.center, np.float32)
    r = p.width * camera.pixel_scale
    lines: list[np.ndarray] = []
    for k, d in enumerate(p.directions):
        n = (np.asarray(d, np.float64) / np.linalg.norm(d)).astype(np.float32)
        mask = valid.copy()
        if ao_f is not None:
            mask &= ao_f < p.lit - k * p.step
        if not mask.any():
            continue
        level = (_distance(pos, n, p, center, spacing) / unit).astype(np.float64)
        level = np.where(mask, level, 0.0)
        # a jump of more than half a spacing between neighbours is a fold or an occlusion
        # edge on the same object: no line may be contoured across it
        jump = np.zeros((H, W), bool)
        jump[:, :-1] |= np.abs(level[:, 1:] - level[:, :-1]) > 0.5
        jump[:-1, :] |= np.abs(level[1:, :] - level[:-1, :]) > 0.5
        mask &= ~jump
        gr, gc = np.gradient(level)
        wave = np.sin(np.pi * level)   # zero exactly where a plane of the family passes
        for rc in find_contours(wave, 0.0, mask=mask):
            if len(rc) < 2:
                continue
            lvl = np.rint(_at(level, rc))
            keep = np.ones(len(rc), bool)
            if octaves:
                odd = np.mod(lvl, 2.0) != 0.0
                if odd.any():
                    world = _at(pos, rc)
                    cell = np.floor(world / np.float32(8.0 * spacing)).astype(np.float32)
                    cell = cell + np.stack([np.full(len(rc), 7.0 * k), lvl, np.zeros(len(rc))], axis=1).astype(np.float32)
                    keep &= ~odd | (ink_hash(cell) < blend)
            # the raster inks the band just above the plane, r pixels across: draw its middle
            g = np.stack([_at(gr, rc), _at(gc, rc)], axis=1)
            norm = np.linalg.norm(g, axis=1, keepdims=True)
            rc = rc + np.where(norm > 1e-9, g / np.maximum(norm, 1e-9), 0.0) * (0.5 * r)
            for piece in _runs(rc, keep):
                lines.append(np.stack([piece[:, 1] + 0.5, piece[:, 0] + 0.5], axis=1))
    return [StrokeGroup.from_polylines("hatch", "lines", lines, r, paint="ink")] if lines else []
