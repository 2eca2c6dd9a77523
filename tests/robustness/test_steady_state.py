"""Many frames in one process: GL objects do not accumulate, memory stays put."""
from __future__ import annotations


import inkgraph
from inkgraph import Executor, FrameRequest

from conftest import ball_graph


def _rss_mb() -> float:
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024.0
    raise AssertionError("no VmRSS")


def test_many_frames_hold_memory_and_gl_objects(write_graph, gl):
    doc = ball_graph()
    doc["nodes"][3]["params"]["half_resolution"] = True
    g = inkgraph.load(write_graph(doc))
    live_before = gl.pool.live
    ex = Executor(g)
    census = None
    for i in range(150):
        view = g.view.model_copy(update={"azimuth": i * 7.0, "zoom": 1.0 + (i % 5) * 0.2})
        ex.render_array(FrameRequest.make(g, view=view))
        if i == 29:
            census, rss = ex.gl_objects(), _rss_mb()
    assert ex.gl_objects() == census
    assert _rss_mb() < rss * 1.10 + 5
    ex.release()
    assert gl.pool.live == live_before      # everything it held went back to the pool
