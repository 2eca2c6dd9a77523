"""The preset with a surface file as context (issue 15 item 7): a SurfaceSource reads
the bundled GIFTI brain, and any surface file swaps in through --set."""
from __future__ import annotations

import numpy as np
import nibabel as nib

import inkgraph
from inkgraph.resources import presets_root


def _octahedron(path, radius=70.0):
    v = np.array([[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]], np.float32) * radius
    f = np.array([[0, 2, 4], [2, 1, 4], [1, 3, 4], [3, 0, 4], [2, 0, 5], [1, 2, 5], [3, 1, 5], [0, 3, 5]], np.int32)
    nib.save(nib.gifti.GiftiImage(darrays=[nib.gifti.GiftiDataArray(v, intent="NIFTI_INTENT_POINTSET"),
                                           nib.gifti.GiftiDataArray(f, intent="NIFTI_INTENT_TRIANGLE")]), path)


def test_the_context_is_a_surface_file(gl, tmp_path):
    g = inkgraph.load(presets_root() / "surface_context.json")
    brain = g.nodes["brain"]
    assert brain.type == "SurfaceSource" and brain.params["path"] == "builtin:icbm152_2009a/brain_surface.gii"
    assert not any(spec.type in ("IsoExtract", "VolumeSource") for spec in g.nodes.values())
    assert g.validate() == []
    bundled = np.asarray(g.render(size=(120, 114), ssaa=1, output="hatch.ink"))
    # any GIFTI of one's own swaps in: an octahedron's hatching fills its projection
    _octahedron(tmp_path / "mine.gii")
    g.set_param("brain.path", str(tmp_path / "mine.gii"))
    g.set_param("tracts.path", "builtin:bundles/cst_r.trk")
    assert g.validate() == []
    mine = np.asarray(g.render(size=(120, 114), ssaa=1, output="hatch.ink"))
    ink_bundled, ink_mine = bundled[..., 0] < 128, mine[..., 0] < 128      # black lines on white
    assert ink_bundled.mean() > 0.02 and ink_mine.mean() > 0.01
    assert not np.array_equal(ink_mine, ink_bundled)
