"""How closely vector line art matches the raster render (issue 17's measures).

Shared by the tests and ``benchmarks/vector_bench.py``.
"""
from __future__ import annotations

import io
from pathlib import Path

import numpy as np

__all__ = ["rasterize_svg", "compare_to_raster"]


def rasterize_svg(svg: str | bytes | Path, size: tuple[int, int]) -> np.ndarray:
    """An SVG file (path) or document (str/bytes) drawn by CairoSVG at ``size`` (W, H), as
    ``(H, W)`` uint8 gray levels."""
    import cairosvg
    from PIL import Image

    kw = {"url": str(svg)} if isinstance(svg, Path) else {"bytestring": svg.encode() if isinstance(svg, str) else svg}
    # on white paper: a plotter file has no paper rectangle of its own
    png = cairosvg.svg2png(output_width=size[0], output_height=size[1], background_color="white", **kw)
    return np.asarray(Image.open(io.BytesIO(png)).convert("L"))


def compare_to_raster(vector: np.ndarray, raster: np.ndarray, block: int = 32, near_px: float = 2.0) -> dict:
    """Compare two ``(H, W)`` uint8 gray images of one figure.

    Returns
    -------
    dict
        ``blocks``: the blocks of ``block`` pixels that hold ink in either image;
        ``blocks_within``: the fraction of them whose ink coverage (mean darkness 0..1)
        differs by at most 0.08; ``vector_near`` / ``raster_near``: the fraction of each
        image's ink pixels (gray below half) within ``near_px`` pixels of the other's ink;
        ``coverage_vector`` / ``coverage_raster``: mean darkness of the whole images.
    """
    from scipy import ndimage

    v = 1.0 - np.asarray(vector, np.float64) / 255.0
    r = 1.0 - np.asarray(raster, np.float64) / 255.0
    h, w = v.shape
    hb, wb = h // block, w // block
    vb = v[: hb * block, : wb * block].reshape(hb, block, wb, block).mean(axis=(1, 3))
    rb = r[: hb * block, : wb * block].reshape(hb, block, wb, block).mean(axis=(1, 3))
    inked = (vb > 0.002) | (rb > 0.002)
    diff = np.abs(vb - rb)[inked]
    v_ink, r_ink = v > 0.5, r > 0.5
    dist_to_r = ndimage.distance_transform_edt(~r_ink)
    dist_to_v = ndimage.distance_transform_edt(~v_ink)
    return {
        "blocks": int(inked.sum()),
        "blocks_within": float((diff <= 0.08).mean()) if diff.size else 1.0,
        "vector_near": float((dist_to_r[v_ink] <= near_px).mean()) if v_ink.any() else 1.0,
        "raster_near": float((dist_to_v[r_ink] <= near_px).mean()) if r_ink.any() else 1.0,
        "coverage_vector": float(v.mean()),
        "coverage_raster": float(r.mean()),
    }
