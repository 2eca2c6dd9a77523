"""Hatch lines drawn like pen strokes: unbroken across zoom levels, no crumbs."""
from __future__ import annotations

import numpy as np
import pytest

from inkgraph import testing
from inkgraph.nodes import GBuffer, HatchLayer
from inkgraph.nodes.hatch import growth_for_fraction

from _stroke_metrics import crumb_fraction, disc, line_ends_per_1000px

SIZE = (256, 256)


def _sphere_ink(zoom, **params):
    sphere = testing.uv_sphere(50.0)
    cam = testing.camera([sphere.bounds], SIZE, {"zoom": zoom})
    gb = testing.run_node(GBuffer(), camera=cam, meshes=[sphere])["gbuffer"]
    node = HatchLayer({"spacing": 8, "width": 1.5, "directions": [(0, 0, 1)], "ao_guided": False, **params})
    ink = testing.read(testing.run_node(node, camera=cam, gbuffer=gb)["ink"])[..., 0] > 127
    obj = testing.read(gb.position)[..., 3] > 0
    return ink, obj


@pytest.mark.parametrize("zoom", [1.0, 1.5, 2.0])
def test_slice_lines_run_unbroken_across_the_sphere(gl, zoom):
    """Slices of a sphere are whole circles: inside 80 % of its radius almost no line
    ends, whatever zoom level the octave adaptation is at (the lines it adds grow in one
    at a time instead of piece by piece on a grid of cells)."""
    ink, obj = _sphere_ink(zoom)
    per_1000, ends, length = line_ends_per_1000px(ink, disc(obj, 0.8))
    assert length > 800
    assert per_1000 <= 1.0, (ends, length)


def test_the_growth_keeps_the_drawn_fraction():
    """The new lines' drawn share is the octave blend's, so the tone is unchanged."""
    ranks = np.array([int(f"{m:08b}"[::-1], 2) for m in range(256)]) / 256.0
    for f in (0.0, 0.01, 0.2, 0.5, 0.77, 0.99, 1.0):
        g = growth_for_fraction(f)
        drawn = np.clip((g - ranks * (1 - 1 / 32)) * 32, 0, 1).mean()
        assert drawn == pytest.approx(f, abs=1e-6)


def test_metrics_see_seams_and_crumbs():
    """The measures themselves: a broken line has ends, dots are crumbs."""
    ink = np.zeros((40, 100), bool)
    ink[10:12, 5:95] = True                      # one line: 2 ends
    ink[25:27, 5:45] = ink[25:27, 50:95] = True  # one line broken once: 4 ends
    region = np.ones_like(ink)
    assert line_ends_per_1000px(ink, region)[1] == 6
    ink[35, 10] = ink[35, 20] = True              # two dots
    assert crumb_fraction(ink) == pytest.approx(2 / ink.sum())
