"""`TrackDensity`: a track-density volume from streamlines (paper §5: the experts asked
for "probabilistic tractography data"; track-density imaging after Calamante et al.
2010)."""
from __future__ import annotations

from typing import Literal

import numpy as np
from pydantic import Field

from inkgraph.errors import DataError
from inkgraph.node import Input, Node, NodeParams, Output
from inkgraph.ports import StreamlinesData, VolumeData

__all__ = ["TrackDensity", "track_density"]


def track_density(streamlines: StreamlinesData, affine: np.ndarray, shape: tuple[int, int, int]) -> np.ndarray:
    """How many streamlines pass through each voxel of a grid (each counted once a voxel).

    Every segment is sampled at a quarter of the smallest voxel side, so a streamline
    marks each voxel it crosses, however coarse its points.

    Parameters
    ----------
    affine : (4, 4) ndarray
        Voxel index to world mm of the grid.
    shape : (I, J, K)

    Returns
    -------
    (I, J, K) float32 ndarray
    """
    pts = np.asarray(streamlines.points, np.float64)
    lengths = np.asarray(streamlines.lengths, np.int64)
    ids = np.repeat(np.arange(len(lengths)), lengths)
    step = 0.25 * float(np.sqrt((affine[:3, :3] ** 2).sum(0)).min())
    # segments: from each point to the next of the same streamline
    same = np.zeros(len(pts), bool)
    same[:-1] = ids[:-1] == ids[1:]
    a, b, sid = pts[:-1][same[:-1]], pts[1:][same[:-1]], ids[:-1][same[:-1]]
    n = np.maximum(np.ceil(np.linalg.norm(b - a, axis=1) / step).astype(np.int64), 1)
    seg = np.repeat(np.arange(len(a)), n)
    t = (np.arange(n.sum()) - np.repeat(np.cumsum(n) - n, n)) / np.repeat(n, n)
    samples = np.concatenate([a[seg] + t[:, None] * (b[seg] - a[seg]), pts[~same]])   # and each last point
    owner = np.concatenate([sid[seg], ids[~same]])
    inv = np.linalg.inv(affine)
    ijk = np.rint(samples @ inv[:3, :3].T + inv[:3, 3]).astype(np.int64)
    inside = np.all((ijk >= 0) & (ijk < np.asarray(shape)), axis=1)
    linear = np.ravel_multi_index(tuple(ijk[inside].T), shape)
    pairs = np.unique(owner[inside] * np.int64(np.prod(shape)) + linear)   # a streamline counts once a voxel
    counts = np.bincount(pairs % np.int64(np.prod(shape)), minlength=int(np.prod(shape)))
    return counts.reshape(shape).astype(np.float32)


class TrackDensity(Node):
    """A track-density volume: the share of streamlines through each voxel.

    Track-density imaging (Calamante et al. 2010) on a grid of ``voxel_size`` mm around
    the streamlines, or on the grid of a ``reference`` volume (the T1's, for instance),
    smoothed by ``smooth`` mm.  ``scale`` ``fraction`` gives the share of all streamlines
    through a voxel, a connection-probability map of the kind probabilistic
    tractography writes; ``max`` scales the densest voxel to 1.  Draw it on the planes
    with PlaneSlice (``style`` stipple, ``invert``: more streamlines, more dots) and as a
    soft envelope with IsoExtract at two or three levels.  A probability NIfTI from
    another tool goes the same way through a VolumeSource.
    """

    category = "Geometry"
    inputs = {
        "streamlines": Input("Streamlines"),
        "reference": Input("Volume", required=False, description="A volume whose grid (affine and shape) the density takes."),
    }
    outputs = {"volume": Output("Volume", "Track density 0..1 (see scale).")}

    class Params(NodeParams):
        voxel_size: float = Field(2.0, ge=0.25, le=20, description="Voxel side of the density grid, mm (without a reference).")
        smooth: float = Field(1.5, ge=0, le=20, description="Gaussian smoothing, mm (sigma); 0 = none.")
        margin: float = Field(6.0, ge=0, le=100, description="Margin of the grid around the streamlines, mm (without a reference).")
        scale: Literal["fraction", "max"] = Field("max", description="fraction: the share of streamlines per voxel; max: the densest voxel is 1.")

    def run(self, ctx, streamlines, reference=None):
        p = self.params
        if streamlines.n_streamlines == 0:
            raise DataError(f"{streamlines.source or 'the streamlines'}: no streamlines to count")
        if reference is not None:
            affine, shape = np.asarray(reference.affine, float), tuple(int(x) for x in reference.array.shape[:3])
        else:
            lo = streamlines.points.min(0) - p.margin
            hi = streamlines.points.max(0) + p.margin
            shape = tuple(int(x) for x in np.ceil((hi - lo) / p.voxel_size).astype(int) + 1)
            if np.prod(shape) > 256**3:
                raise DataError(f"voxel_size {p.voxel_size} mm makes a {shape[0]}x{shape[1]}x{shape[2]} grid; raise voxel_size")
            affine = np.diag([p.voxel_size] * 3 + [1.0])
            affine[:3, 3] = lo
        density = track_density(streamlines, affine, shape)
        if p.smooth > 0:
            from scipy.ndimage import gaussian_filter

            sides = np.sqrt((affine[:3, :3] ** 2).sum(0))
            density = gaussian_filter(density, p.smooth / sides, mode="constant").astype(np.float32)
        top = float(density.max())
        if p.scale == "fraction":
            density /= float(streamlines.n_streamlines)
        elif top > 0:
            density /= top
        return {"volume": VolumeData(density, affine, f"track density of {streamlines.source or 'streamlines'}")}
