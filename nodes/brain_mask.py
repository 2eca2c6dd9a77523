"""`BrainMask`: brain extraction from a T1 with its skull (paper §4.3: the method needs a
skull-stripped T1; here the figure starts from the scan as it comes)."""
from __future__ import annotations

import numpy as np
from pydantic import Field

from inkgraph.errors import DataError
from inkgraph.node import Input, Node, NodeParams, Output
from inkgraph.ports import VolumeData

from .plane_slice import finite_volume

__all__ = ["BrainMask", "brain_mask"]


def brain_mask(t1: np.ndarray, voxel_mm: np.ndarray, *, median_radius: int = 1, opening_mm: float = 4.0) -> np.ndarray:
    """A brain mask of a T1 that still has its skull and scalp.

    Template-free, in the manner of dipy's ``median_otsu``: a median filter, Otsu's
    threshold (the head apart from the air), then a morphological opening by
    ``opening_mm``: the erosion cuts the brain loose from the scalp across the dark bone
    and CSF between them, the largest component that is left is the brain, and the
    dilation grows it back (within the head, holes filled).

    Parameters
    ----------
    t1 : (I, J, K) ndarray
    voxel_mm : (3,) ndarray
        Voxel sides in mm (the opening is a ball in mm, whatever the voxel size).

    Returns
    -------
    (I, J, K) bool ndarray
    """
    from scipy import ndimage as ndi
    from skimage.filters import threshold_otsu

    smooth = ndi.median_filter(t1, size=2 * median_radius + 1) if median_radius > 0 else t1
    head = smooth > threshold_otsu(smooth)
    r = np.maximum(np.round(opening_mm / np.asarray(voxel_mm, float)).astype(int), 1)
    g = np.ogrid[tuple(slice(-k, k + 1) for k in r)]
    ball = sum((x / max(k, 1)) ** 2 for x, k in zip(g, r)) <= 1.0
    core = ndi.binary_erosion(head, ball)
    labels, n = ndi.label(core)
    if n == 0:
        raise DataError(f"nothing is left of the head after an opening of {opening_mm:g} mm; lower opening_mm")
    sizes = np.bincount(labels.ravel())
    sizes[0] = 0
    brain = ndi.binary_dilation(labels == int(np.argmax(sizes)), ball) & head
    return ndi.binary_fill_holes(brain)


class BrainMask(Node):
    """The brain of a T1 with its skull, as a 0/1 mask volume on the T1's grid.

    Link ``mask`` to TissueClasses (and use it for the iso-surface with IsoExtract at
    0.5) so a figure needs only the scan as it comes and a tractogram.  See `brain_mask`
    for the method; ``opening_mm`` must exceed half the thickness of what joins the
    brain to the scalp (bone and CSF are dark in a T1) and stay below the brain's
    narrowest part.  Computed once per T1 and parameters.
    """

    category = "Sources"
    inputs = {"t1": Input("Volume", description="A T1-weighted volume with its skull.")}
    outputs = {"mask": Output("Volume", "1 in the brain, 0 elsewhere, on the T1's grid.")}

    class Params(NodeParams):
        opening_mm: float = Field(4.0, ge=0.5, le=20, description="Radius of the morphological opening that cuts the brain from the scalp, mm.")
        median_radius: int = Field(1, ge=0, le=4, description="Median filter radius before the threshold, voxels (0 = none).")

    def run(self, ctx, t1):
        p = self.params
        t1 = finite_volume(t1)
        voxel = np.sqrt((np.asarray(t1.affine)[:3, :3] ** 2).sum(0))

        def compute():
            m = brain_mask(t1.array, voxel, median_radius=p.median_radius, opening_mm=p.opening_mm)
            return VolumeData(m.astype(np.float32), t1.affine, f"brain mask of {t1.source or 'T1'}")

        return {"mask": t1.cached(("brain mask", p.opening_mm, p.median_radius), compute)}
