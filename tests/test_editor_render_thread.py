"""The editor's render thread (its own GL context, no window): only dirty nodes
re-run, newer requests supersede older ones, failures land on their node."""
from __future__ import annotations

import threading

import numpy as np
import pytest
from pydantic import Field

import inkgraph
from inkgraph import ParamError
from inkgraph.editor import EditorModel, RenderThread
from inkgraph.node import Input, Node, NodeParams, Output
from inkgraph.registry import NodeRegistry

from conftest import ball_graph

SIZE = (96, 80)


class Gate(Node):
    """Pass a volume through; wait for a test's signal first, or fail on request."""

    category = "Test"
    inputs = {"volume": Input("Volume")}
    outputs = {"volume": Output("Volume")}
    entered = threading.Event()
    release = threading.Event()

    class Params(NodeParams):
        wait: bool = Field(False, description="Block until the test releases the gate.")
        fail: bool = Field(False, description="Raise a ParamError.")
        tag: int = Field(0, ge=0, le=100, description="Changes the cache key.")

    def run(self, ctx, volume):
        if self.params.fail:
            raise ParamError("the gate is shut (tag 7)")
        if self.params.wait:
            Gate.entered.set()
            assert Gate.release.wait(60)
        return {"volume": volume}


@pytest.fixture
def gated(write_graph, tmp_path):
    reg = NodeRegistry()
    reg.register_from(inkgraph.nodes, origin="inkgraph")
    reg.register(Gate, origin="test")
    d = ball_graph()
    d["nodes"].insert(1, {"id": "gate", "type": "Gate", "params": {}})
    d["links"][0] = {"from": "vol.volume", "to": "gate.volume"}
    d["links"].insert(1, {"from": "gate.volume", "to": "iso.volume"})
    model = EditorModel.open(write_graph(d), registry=reg, recovery_root=tmp_path / "rec")
    rt = RenderThread(reg)
    yield model, rt
    Gate.release.set()
    rt.close()
    Gate.entered.clear()
    Gate.release.clear()


@pytest.fixture
def editing(write_graph, tmp_path):
    model = EditorModel.open(write_graph(ball_graph()), recovery_root=tmp_path / "rec")
    rt = RenderThread()
    yield model, rt
    rt.close()


def test_slider_drag_reruns_only_the_hatching(editing):
    model, rt = editing
    first = rt.wait(rt.submit(model.graph, SIZE, [model.graph.output]))
    assert first.errors == {} and first.images["out.image"].shape == (80, 96, 4)
    assert first.run_counts == {"vol": 1, "iso": 1, "gb": 1, "ao": 1, "hatch": 1, "out": 1}
    images = []
    for v in (7.0, 8.0, 9.0, 10.0):
        model.set_param("hatch", "spacing", v, coalesce=True)
        r = rt.wait(rt.submit(model.graph, SIZE, [model.graph.output]))
        assert r.run_counts == {"vol": 0, "iso": 0, "gb": 0, "ao": 0, "hatch": 1, "out": 1}
        images.append(r.images["out.image"])
    assert rt.run_counts() == {"vol": 1, "iso": 1, "gb": 1, "ao": 1, "hatch": 5, "out": 5}
    # wider spacing, less ink
    ink = [int((img[..., 0] < 128).sum()) for img in images]
    assert ink[0] > ink[-1] > 0, ink


def test_preview_matches_a_render_on_the_main_thread(editing, gl):
    model, rt = editing
    model.set_view(azimuth=60.0)
    r = rt.wait(rt.submit(model.graph, SIZE, [model.graph.output], ssaa=2, dpi=48.0))
    ref = model.graph.render(size=SIZE, ssaa=2, dpi=48.0)
    assert np.array_equal(r.images["out.image"], ref)
    assert r.floats["out.image"].shape == (80 * 96 * 4,)
    assert r.floats["out.image"].max() == 1.0  # white paper, float RGBA for the texture


def test_a_result_carries_the_camera_its_frame_was_drawn_with(editing):
    """The editor maps a plane drag on the preview through it."""
    from inkgraph.camera import make_camera

    model, rt = editing
    r = rt.wait(rt.submit(model.graph, SIZE, [model.graph.output], ssaa=2))
    cam = r.camera
    assert cam is not None and cam.size == (2 * SIZE[0], 2 * SIZE[1])
    # turned as the graph's view says (the rotation does not depend on the scene's bounds)
    expected = make_camera(model.graph.view, [np.array([[-1.0, -1.0, -1.0], [1.0, 1.0, 1.0]])], cam.size)
    assert np.allclose(cam.view[:3, :3], expected.view[:3, :3])
    model.set_view(azimuth=model.graph.view.azimuth + 90)
    turned = rt.wait(rt.submit(model.graph, SIZE, [model.graph.output], ssaa=2)).camera
    assert not np.allclose(turned.view, cam.view)
    assert np.allclose(turned.center, cam.center)  # orbiting about the same scene centre


def test_a_preview_request_draws_levels_of_detail(editing, gl):
    model, rt = editing
    model.set_param("iso", "lod_triangles", 500)
    settled = rt.wait(rt.submit(model.graph, SIZE, [model.graph.output]))
    dragging = rt.wait(rt.submit(model.graph, SIZE, [model.graph.output], preview=True))
    assert settled.errors == dragging.errors == {}
    assert np.array_equal(settled.images["out.image"], model.graph.render(size=SIZE))
    assert not np.array_equal(dragging.images["out.image"], settled.images["out.image"])


def test_waiting_requests_are_superseded_by_the_newest(editing):
    model, rt = editing
    rt.wait(rt.submit(model.graph, SIZE, [model.graph.output]))
    with rt._cond:  # hold the thread back while ten edits arrive
        for v in range(10):
            model.set_param("hatch", "spacing", 5.0 + v, coalesce=True)
            last = rt.submit(model.graph, SIZE, [model.graph.output])
    r = rt.wait(last)
    assert r.serial == last and r.superseded == 9
    assert r.run_counts["hatch"] == 1 and rt.run_counts()["hatch"] == 2


def test_a_render_in_flight_stops_for_a_newer_edit(gated):
    model, rt = gated
    rt.wait(rt.submit(model.graph, SIZE, [model.graph.output]))
    model.set_param("gate", "wait", True)
    slow = rt.submit(model.graph, SIZE, [model.graph.output])
    assert Gate.entered.wait(60)  # the slow render is inside the gate node
    model.set_param("gate", "wait", False)
    model.set_param("gate", "tag", 1)
    newer = rt.submit(model.graph, SIZE, [model.graph.output])
    Gate.release.set()
    r = rt.wait(newer)
    assert r.serial == newer
    counts = rt.run_counts()
    # the slow request stopped after the gate: its iso-surface, G-buffer... never ran
    assert counts["gate"] == 3 and counts["iso"] == 2 and counts["out"] == 2
    assert slow not in rt._results


def test_a_preview_in_flight_is_finished_not_stopped(gated):
    model, rt = gated
    rt.wait(rt.submit(model.graph, SIZE, [model.graph.output]))
    model.set_param("gate", "wait", True)
    dragging = rt.submit(model.graph, SIZE, [model.graph.output], preview=True)
    assert Gate.entered.wait(60)
    model.set_param("gate", "wait", False)
    model.set_param("gate", "tag", 1)
    newer = rt.submit(model.graph, SIZE, [model.graph.output], preview=True)
    Gate.release.set()
    assert rt.wait(newer).serial == newer
    # the view-drag frame in flight ran to the end: three figures composited
    assert dragging < newer and rt.run_counts()["out"] == 3


def test_a_failing_node_reports_on_itself(gated):
    model, rt = gated
    good = rt.wait(rt.submit(model.graph, SIZE, [model.graph.output, "ao.ao"]))
    assert set(good.images) == {"out.image", "ao.ao"}
    model.set_param("gate", "fail", True)
    r = rt.wait(rt.submit(model.graph, SIZE, [model.graph.output]))
    assert r.node_errors == {"gate": ["the gate is shut (tag 7)"]}
    assert r.errors == {"out.image": "node 'gate' (Gate): the gate is shut (tag 7)"}
    assert r.images == {}


def test_missing_data_is_a_problem_of_its_node(editing, tmp_path):
    model, rt = editing
    model.set_param("vol", "path", "gone.nii.gz")
    r = rt.wait(rt.submit(model.graph, SIZE, [model.graph.output]))
    assert r.node_errors == {"vol": [f"{tmp_path / 'gone.nii.gz'}: no such file"]}
    assert r.errors["out.image"] == f"node 'vol' (VolumeSource): {tmp_path / 'gone.nii.gz'}: no such file"


def test_an_unlinked_new_node_does_not_stop_the_figure(editing):
    model, rt = editing
    nid = model.add_node("HatchLayer")
    r = rt.wait(rt.submit(model.graph, SIZE, [model.graph.output, f"{nid}.ink", "iso.mesh"]))
    assert "out.image" in r.images
    assert r.errors == {f"{nid}.ink": "node 'hatch_layer' (HatchLayer): required input 'gbuffer' (GBuffer) is not connected"}
    assert r.node_errors == {nid: ["required input 'gbuffer' (GBuffer) is not connected"]}
    assert r.summaries["iso.mesh"].startswith("Mesh: ") and r.summaries["iso.mesh"].endswith(" triangles")
    model.connect("gb.gbuffer", f"{nid}.gbuffer")
    r = rt.wait(rt.submit(model.graph, SIZE, [model.graph.output, f"{nid}.ink"]))
    assert set(r.images) == {"out.image", f"{nid}.ink"} and r.errors == {}
    assert r.run_counts[nid] == 1 and r.run_counts["iso"] == 0


def test_node_warnings_come_back_on_their_node(editing):
    model, rt = editing
    model.set_param("iso", "threshold", 5000.0)
    r = rt.wait(rt.submit(model.graph, SIZE, [model.graph.output]))
    assert r.node_warnings == {"iso": ["threshold 5000.0 lies outside the volume's values (0 to 100); the surface is empty"]}
    assert "out.image" in r.images and (r.images["out.image"][..., :3] == 255).all()  # paper only
    # the warning stays while the surface comes from the cache, and goes once it is re-extracted
    model.set_param("hatch", "spacing", 9.0)
    r = rt.wait(rt.submit(model.graph, SIZE, [model.graph.output]))
    assert r.run_counts["iso"] == 0 and r.node_warnings == {"iso": ["threshold 5000.0 lies outside the volume's values (0 to 100); the surface is empty"]}
    model.set_param("iso", "threshold", 50.0)
    r = rt.wait(rt.submit(model.graph, SIZE, [model.graph.output]))
    assert r.node_warnings == {}
