"""Tiled rendering equals the untiled image; red-cyan anaglyphs have the right parallax."""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import inkgraph
from inkgraph import Executor, FrameRequest
from inkgraph.camera import make_camera
from inkgraph.view import View

from conftest import ball_graph


@pytest.fixture
def ball(write_graph, gl):
    doc = ball_graph()
    doc["nodes"][3]["params"].update(half_resolution=True)
    return inkgraph.load(write_graph(doc))


@pytest.mark.parametrize("ssaa", [1, 2])
def test_a_tiled_render_equals_the_untiled_one(ball, ssaa):
    ex = Executor(ball)
    req = FrameRequest.make(ball, size=(200, 160), ssaa=ssaa)
    whole = ex.render_array(req)
    margin = ex.screen_margin(req)
    tiled = ex.render_array(dataclasses.replace(req, max_tile=2 * margin + 64))
    assert tiled.shape == whole.shape
    same = (tiled == whole).all(axis=-1).mean()
    assert same >= 0.995, same
    assert (whole[..., 0] < 128).mean() > 0.01  # there is ink to compare


def test_tiles_are_too_small_for_the_overlap(ball):
    ex = Executor(ball)
    req = FrameRequest.make(ball, size=(200, 160), max_tile=64)
    with pytest.raises(inkgraph.ParamError, match="cannot hold the .*-pixel overlap"):
        ex.render_array(req)


def test_off_axis_stereo_parallax():
    """Left eye shifted by -e/2, right by +e/2: points nearer than the convergence plane
    appear further right in the left eye than in the right eye (crossed parallax)."""
    bounds = [np.array([[-50, -50, -50], [50, 50, 50.0]])]
    conv_view = View()
    def project(point, offset):
        cam = make_camera(conv_view.model_copy(update={"eye_offset": offset}), bounds, (200, 200))
        clip = cam.proj @ cam.view @ np.append(point, 1.0)
        return clip[0] / clip[3]
    near = np.array([-40.0, 0, 0])     # camera looks along +x, so smaller x is nearer
    far = np.array([40.0, 0, 0])
    centre = np.zeros(3)
    e = 10.0
    assert project(near, -e / 2) > project(near, e / 2)       # crossed
    assert project(far, -e / 2) < project(far, e / 2)         # uncrossed
    assert project(centre, -e / 2) == pytest.approx(project(centre, e / 2), abs=1e-9)  # zero at convergence


def test_anaglyph_channels(ball):
    ex = Executor(ball)
    req = FrameRequest.make(ball, size=(160, 128))
    ana = ex.render_array(dataclasses.replace(req, stereo="anaglyph", eye_separation=12.0))
    left = ex.render_array(dataclasses.replace(req, view=req.view.model_copy(update={"eye_offset": -6.0})))
    right = ex.render_array(dataclasses.replace(req, view=req.view.model_copy(update={"eye_offset": 6.0})))
    assert np.array_equal(ana[..., 0], left[..., 0])       # gray images: channel = gray level
    assert np.array_equal(ana[..., 1], right[..., 0]) and np.array_equal(ana[..., 2], right[..., 0])
    assert not np.array_equal(left, right)
    # view-independent results are reused between the eyes
    assert ex.run_counts()["iso"] == 1
