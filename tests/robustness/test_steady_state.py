"""Many frames, or many parameter changes, in one process: GL objects do not
accumulate, memory stays put."""
from __future__ import annotations

import gc

import numpy as np

import inkgraph
from inkgraph import Executor, FrameRequest
from inkgraph.derived import derived_cache

from conftest import ball_graph


def _rss_mb() -> float:
    gc.collect()      # what Python holds after a collection, not garbage waiting for one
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
    census, rss = None, {}
    for i in range(150):
        view = g.view.model_copy(update={"azimuth": i * 7.0, "zoom": 1.0 + (i % 5) * 0.2})
        ex.render_array(FrameRequest.make(g, view=view))
        if i == 29:
            census = ex.gl_objects()
        if i in (29, 89, 149):
            rss[i] = _rss_mb()
    assert ex.gl_objects() == census
    # A leak grows every window alike; the allocator's and the driver's one-off
    # growth (pages kept after a free, the session's other threads) does not.  A leak
    # of one 160x128 frame's buffers a frame would be 60 x 0.6 MB a window.
    assert rss[149] - rss[89] < 15, rss
    assert rss[149] < rss[29] + 40, rss
    ex.release()
    assert gl.pool.live == live_before      # everything it held went back to the pool


def _cut_graph() -> dict:
    """The ball, smoothed, surfaced and cut: PlaneMask samples the smoothed volume."""
    doc = ball_graph()
    doc["nodes"] += [
        {"id": "planes", "type": "CuttingPlanes", "params": {"planes": [{"point": [0.0, 0.0, 0.0], "normal": [-1.0, 0.0, 0.0]}]}},
        {"id": "cut", "type": "PlaneMask", "params": {"threshold": 50.0, "smooth": 0.5}},
    ]
    doc["links"] += [
        {"from": "planes.planes", "to": "gb.clip"},
        {"from": "planes.planes", "to": "cut.planes"},
        {"from": "vol.volume", "to": "cut.volume"},
        {"from": "gb.gbuffer", "to": "cut.gbuffer"},
        {"from": "cut.mask", "to": "out.cut"},
    ]
    doc["settings"]["size"] = [48, 40]
    return doc


# five knobs: change 10 and change 200 fall on the same point of the cycle
_KNOBS = [
    ("cut.smooth", lambda i: 0.3 + 0.05 * (i % 37)),
    ("iso.smooth", lambda i: 0.2 + 0.05 * (i % 31)),
    ("cut.threshold", lambda i: 45.0 + 0.25 * (i % 29)),
    ("iso.threshold", lambda i: 45.0 + 0.25 * (i % 23)),
    ("hatch.spacing", lambda i: 5.0 + 0.1 * (i % 19)),
]


def test_parameter_changes_release_their_uploads_and_smoothed_copies(write_graph, gl):
    g = inkgraph.load(write_graph(_cut_graph()))
    gl.uploads.release()        # other tests' uploads on this shared runtime: made again if needed
    g.render()
    first = np.asarray(g.render())
    assert (first[..., 0] == 255).any() and (first[..., 0] < 128).any()     # the cut face and some ink
    census = None
    for i in range(200):
        target, value = _KNOBS[i % len(_KNOBS)]
        g.set_param(target, value(i))
        g.render()
        if i + 1 == 10:
            census = g.executor.gl_objects()
    end = g.executor.gl_objects()
    # the cut's smoothed copies of the last few frames are uploaded, no more: each as its
    # 3D texture and its one plane's 2D section (PlaneMask samples an axis-aligned plane's
    # section), so at most three copies make six uploads
    assert end == census, (census, end)
    assert 1 <= end["uploads"] <= 6, end
    # every cached smoothed copy is one of the values the knobs take, well under the budget
    assert derived_cache().nbytes <= derived_cache().budget
    g.executor.release()


def test_an_upload_goes_when_its_volume_does(gl):
    from inkgraph.gpu.uploads import UploadCache
    from inkgraph.values import VolumeData

    uploads = UploadCache(gl.ctx)
    vol = VolumeData(np.zeros((4, 5, 6), np.float32), np.eye(4))
    tex = uploads.texture3d(vol)
    assert uploads.texture3d(vol) is tex and tex.size == (4, 5, 6)
    smooth = vol.smoothed(1.0)
    assert vol.smoothed(1.0) is smooth             # derived once, from the bounded cache
    uploads.texture3d(smooth)
    assert len(uploads) == 2 and uploads.nbytes == 2 * 4 * 5 * 6 * 4
    vol.modified()                                 # changed in place: a new copy
    assert uploads.texture3d(vol) is not tex
    del vol, smooth, tex
    gc.collect()
    len(derived_cache())                           # the cache lets the smoothed copy go
    gc.collect()
    assert len(uploads) == 0 and uploads.nbytes == 0   # every copy went with its data
    assert uploads.collect() == 3                  # and was released, on this thread


def test_the_budget_evicts_the_least_recently_used_upload_after_the_frame(gl):
    from inkgraph.gpu.uploads import UploadCache
    from inkgraph.values import VolumeData

    one = 8 * 8 * 8 * 4
    uploads = UploadCache(gl.ctx, budget=2 * one)
    a, b, c = (VolumeData(np.full((8, 8, 8), k, np.float32), np.eye(4)) for k in range(3))
    ta = uploads.texture3d(a)
    uploads.texture3d(b)
    uploads.texture3d(a)                           # a used again: b is now the oldest
    uploads.texture3d(c)
    assert len(uploads) == 2 and uploads.nbytes == 2 * one
    assert uploads.texture3d(a) is ta              # b went, a stayed
    assert uploads.collect() == 1                  # b's texture released between frames
    uploads.release()
