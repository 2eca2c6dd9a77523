"""The planner without a GL context: run order, cache keys, what is stale."""
from __future__ import annotations

import numpy as np
import pytest

import inkgraph
from inkgraph.camera import make_camera
from inkgraph.planner import FrameRequest, Planner, camera_key

from conftest import ball_graph

CHAIN = ["vol", "iso", "gb", "ao", "hatch", "out"]


@pytest.fixture
def ball(write_graph):
    return inkgraph.load(write_graph(ball_graph()))


def _camera(graph, request):
    # the bounds the ball's surface would give: no GPU, no extraction needed
    box = np.array([[-28.0, -28.0, -28.0], [28.0, 28.0, 28.0]])
    return make_camera(request.view, [box], request.framebuffer_size, request.pixel_scale)


def _plan(planner, graph, request, cached=None):
    return planner.plan(request, camera=_camera(graph, request), cached=cached)


def test_the_run_order_puts_each_node_after_what_it_reads(ball):
    plan = Planner(ball).plan(FrameRequest.make(ball))
    assert plan.order == CHAIN
    assert plan.static == ["vol", "iso"] and plan.dynamic == ["gb", "ao", "hatch", "out"]
    assert plan.targets == [("out", "image")]
    # only what an intermediate needs is planned
    assert Planner(ball).plan(FrameRequest.make(ball), ["gb.gbuffer"]).order == ["vol", "iso", "gb"]


def test_without_a_camera_only_the_view_independent_nodes_are_keyed(ball):
    plan = Planner(ball).plan(FrameRequest.make(ball))
    assert set(plan.keys) == {"vol", "iso"} and plan.stale == {"vol", "iso"}


def test_keys_change_for_exactly_the_chain_a_parameter_feeds(ball):
    req = FrameRequest.make(ball)
    planner = Planner(ball)
    before = _plan(planner, ball, req).keys
    assert set(before) == set(CHAIN) and len(set(before.values())) == len(CHAIN)
    assert _plan(Planner(ball.copy()), ball, req).keys == before          # deterministic
    g = ball.copy()
    g.nodes["hatch"].params["spacing"] = 9.0
    planner.update(g)
    after = _plan(planner, g, req).keys
    assert {n for n in CHAIN if after[n] != before[n]} == {"hatch", "out"}
    g.nodes["iso"].params["threshold"] = 40.0
    planner.update(g)
    again = _plan(planner, g, req).keys
    assert {n for n in CHAIN if again[n] != after[n]} == {"iso", "gb", "ao", "hatch", "out"}


def test_a_parameter_change_makes_its_chain_stale(ball):
    req = FrameRequest.make(ball)
    planner = Planner(ball)
    cached = _plan(planner, ball, req).keys            # as if the frame had run
    assert _plan(planner, ball, req, cached).stale == set()
    g = ball.copy()
    g.nodes["ao"].params["radius"] = 9.0
    planner.update(g)
    assert _plan(planner, g, req, cached).stale == {"ao", "hatch", "out"}


def test_a_view_change_makes_the_view_dependent_nodes_stale(ball):
    req = FrameRequest.make(ball)
    planner = Planner(ball)
    cached = _plan(planner, ball, req).keys
    turned = FrameRequest.make(ball, view=ball.view.model_copy(update={"azimuth": 75.0}))
    plan = _plan(planner, ball, turned, cached)
    assert plan.stale == {"gb", "ao", "hatch", "out"}
    assert plan.camera_key == camera_key(_camera(ball, turned), turned.ssaa) != camera_key(_camera(ball, req), req.ssaa)
    # a larger frame is another camera too; the sources and the surface stay
    bigger = FrameRequest.make(ball, size=(320, 256))
    assert _plan(planner, ball, bigger, cached).stale == {"gb", "ao", "hatch", "out"}


def test_another_supersampling_with_the_same_framebuffer_is_another_frame(ball):
    # 100 px at ssaa 2 and 96 dpi has the framebuffer and pixel scale of 200 px at ssaa 1
    # and 192 dpi, but a print Composite makes 2x2 blocks black or white in the first only
    planner = Planner(ball)
    two = FrameRequest.make(ball, size=(100, 80), ssaa=2, dpi=96)
    one = FrameRequest.make(ball, size=(200, 160), ssaa=1, dpi=192)
    assert two.framebuffer_size == one.framebuffer_size and two.pixel_scale == one.pixel_scale
    cached = _plan(planner, ball, two).keys
    assert _plan(planner, ball, one, cached).stale == {"gb", "ao", "hatch", "out"}


def test_a_preview_frame_keys_apart_only_the_nodes_that_draw_it_differently(ball):
    req = FrameRequest.make(ball, preview=True)
    planner = Planner(ball)
    final = _plan(planner, ball, FrameRequest.make(ball)).keys
    preview = planner.plan(req, camera=_camera(ball, req), preview_differs=lambda nid: nid == "gb").keys
    assert {n for n in CHAIN if preview[n] != final[n]} == {"gb", "ao", "hatch", "out"}
    same = planner.plan(req, camera=_camera(ball, req)).keys
    assert same == final


def test_a_bad_output_is_a_graph_error(ball):
    with pytest.raises(inkgraph.GraphError, match=r"output 'iso.image': node 'iso' has no output 'image' \(outputs: mesh\)"):
        Planner(ball).plan(FrameRequest.make(ball), ["iso.image"])
