"""Execution with caching: exactly the affected chain re-runs; resources stay bounded."""
from __future__ import annotations

import numpy as np
import pytest

import inkgraph
from inkgraph import Executor, FrameRequest, ParamError
from inkgraph.executor import FrameCancelled

from conftest import ball_graph


@pytest.fixture
def ball(write_graph, gl):
    return inkgraph.load(write_graph(ball_graph()))


def counts(ex):
    return ex.run_counts()


def test_a_hatching_change_reruns_neither_extraction_nor_gbuffer(ball):
    ex = Executor(ball)
    req = FrameRequest.make(ball)
    ex.render(req)
    assert counts(ex) == {n: 1 for n in ball.nodes}
    g = ball.copy()
    g.nodes["hatch"].params["spacing"] = 9.0
    ex.update(g)
    ex.render(req)
    c = counts(ex)
    assert c["vol"] == c["iso"] == c["gb"] == c["ao"] == 1
    assert c["hatch"] == c["out"] == 2


def test_a_camera_change_reruns_the_view_dependent_nodes_only(ball):
    ex = Executor(ball)
    ex.render(FrameRequest.make(ball))
    view = ball.view.model_copy(update={"azimuth": 75.0})
    ex.render(FrameRequest.make(ball, view=view))
    c = counts(ex)
    assert c["vol"] == c["iso"] == 1
    assert c["gb"] == c["ao"] == c["hatch"] == c["out"] == 2


def test_the_same_request_runs_nothing(ball):
    ex = Executor(ball)
    req = FrameRequest.make(ball)
    a = ex.render_array(req)
    b = ex.render_array(req)
    assert counts(ex) == {n: 1 for n in ball.nodes}
    assert np.array_equal(a, b)


def test_a_threshold_change_reruns_extraction_and_downstream(ball):
    ex = Executor(ball)
    req = FrameRequest.make(ball)
    ex.render(req)
    g = ball.copy()
    g.nodes["iso"].params["threshold"] = 40.0
    ex.update(g)
    ex.render(req)
    c = counts(ex)
    assert c["vol"] == 1 and c["iso"] == 2 and c["gb"] == 2


def test_only_the_requested_output_chain_runs(ball):
    ex = Executor(ball)
    ex.render(FrameRequest.make(ball), ["gb.gbuffer"])
    c = counts(ex)
    assert c["gb"] == 1 and c["hatch"] == 0 and c["out"] == 0


def test_renders_are_identical_pixel_for_pixel(ball):
    a = Executor(ball).render_array(FrameRequest.make(ball))
    b = Executor(ball.copy()).render_array(FrameRequest.make(ball))
    assert np.array_equal(a, b)


def test_many_frames_do_not_grow_gpu_memory(ball, gl):
    ex = Executor(ball)
    for i in range(5):
        ex.render(FrameRequest.make(ball, view=ball.view.model_copy(update={"azimuth": i * 10.0})))
    allocated, live = gl.pool.allocated, gl.pool.live
    for i in range(40):
        ex.render(FrameRequest.make(ball, view=ball.view.model_copy(update={"azimuth": 50 + i * 7.0})))
    assert gl.pool.allocated == allocated
    assert gl.pool.live == live
    ex.release()


def test_figure_is_white_with_ink_on_the_surface_only(ball):
    ex = Executor(ball)
    req = FrameRequest.make(ball)
    img = ex.render_array(req)
    obj = ex.render_array(req, "gb.gbuffer")
    background = (obj[..., :3] == 255).all(-1)
    ink = img[..., 0] < 128
    assert img.shape == (128, 160, 4)
    assert (img[background][:, :3] == 255).all()
    assert ink.any()
    assert not (ink & background).any()
    assert (img[..., 3] == 255).all()                          # opaque paper, no holes
    surface = ~background
    assert 0.05 < ink[surface].mean() < 0.3                    # hatched, not filled (measured 0.12)
    assert img[surface][:, 0].min() == 0                       # the strokes are black
    # black ink on white: gray levels only
    assert (img[..., 0] == img[..., 1]).all() and (img[..., 1] == img[..., 2]).all()


def test_supersampling_keeps_the_output_size(ball):
    img = ball.render(size=(80, 64), ssaa=2)
    assert img.shape == (64, 80, 4)


@pytest.mark.parametrize("size", [(0, 10), (10, -1)])
def test_impossible_sizes(ball, size):
    with pytest.raises(ParamError, match="at least 1 pixel"):
        FrameRequest.make(ball, size=size)


def test_a_size_beyond_the_gpu_limit_fails_before_allocating(ball, gl):
    limit = gl.max_texture_size
    ex = Executor(ball)
    allocated = gl.pool.allocated
    with pytest.raises(ParamError, match=f"needs a {limit + 1}x16 framebuffer; this GPU's limit is {limit}x{limit} pixels"):
        ex.render(FrameRequest.make(ball, size=(limit + 1, 16)))
    assert gl.pool.allocated == allocated
    assert ex.run_counts() == {n: 0 for n in ball.nodes}


def test_every_intermediate_can_be_looked_at(ball):
    for port in ("gb.gbuffer", "ao.ao", "hatch.ink", "out.image"):
        img = ball.render(output=port)
        assert img.shape == (128, 160, 4) and img.dtype == np.uint8
    with pytest.raises(ParamError, match="output 'iso.mesh' is a Mesh, not an image"):
        ball.render(output="iso.mesh")


def test_render_returns_an_array_that_shows_itself(ball, tmp_path):
    from PIL import Image
    import io

    img = ball.render(size=(64, 48))
    assert isinstance(img, np.ndarray) and img.shape == (48, 64, 4)
    png = img._repr_png_()
    assert Image.open(io.BytesIO(png)).size == (64, 48)
    img.save(tmp_path / "x.png")
    assert np.array_equal(np.asarray(Image.open(tmp_path / "x.png").convert("RGBA")), np.asarray(img))
    assert type(img[..., 0] < 128) is np.ndarray   # arithmetic gives plain arrays back


def test_the_plan_says_what_the_next_frame_runs(ball):
    ex = Executor(ball)
    req = FrameRequest.make(ball)
    assert ex.plan(req).stale == {"vol", "iso"}                # the camera waits for the surface
    ex.render(req)
    assert ex.plan(req).stale == set()
    g = ball.copy()
    g.nodes["ao"].params["radius"] = 9.0
    ex.update(g)
    before = counts(ex)
    stale = ex.plan(req).stale
    ex.render(req)
    ran = {n for n, c in counts(ex).items() if c > before[n]}
    assert stale == ran == {"ao", "hatch", "out"}
    turned = FrameRequest.make(ball, view=ball.view.model_copy(update={"azimuth": 75.0}))
    before = counts(ex)
    stale = ex.plan(turned).stale
    ex.render(turned)
    assert stale == {n for n, c in counts(ex).items() if c > before[n]} == {"gb", "ao", "hatch", "out"}


def test_a_frame_stops_between_nodes_when_asked_and_keeps_what_ran(ball):
    asked = []

    def cancel_after_three():
        asked.append(1)
        return len(asked) > 3

    ex = Executor(ball, should_cancel=cancel_after_three)
    req = FrameRequest.make(ball)
    with pytest.raises(FrameCancelled, match="frame stopped before node 'ao'"):
        ex.render(req)
    assert counts(ex) == {"vol": 1, "iso": 1, "gb": 1, "ao": 0, "hatch": 0, "out": 0}
    assert ex.failed_node is None
    ex.should_cancel = None
    ex.render(req)                                             # the rest runs, the surface does not again
    assert counts(ex) == {n: 1 for n in ball.nodes}
    ex.release()


def test_the_node_that_failed_is_named(ball, monkeypatch):
    ex = Executor(ball)
    monkeypatch.setattr(type(ex.node("hatch")), "run", lambda self, ctx, **kw: 1 / 0)
    with pytest.raises(ZeroDivisionError):
        ex.render(FrameRequest.make(ball))
    assert ex.failed_node == "hatch"
    ex.release()
