"""PlaneMask with each axis-aligned plane's section as a 2D texture against the 3D lookups.

    python benchmarks/plane_mask_bench.py [GRAPH] [--frames 8] [--size 935x888] [--ssaa N]

GRAPH defaults to the fig01 preset.  Two executors on one GL context render the same
orbit (azimuth steps of 360/FRAMES after 2 warm-up positions), taking turns at each
camera position (so a slow spell of a shared machine falls on both alike): one with
``PlaneMask``'s section textures (``nodes/plane_mask.py``, ``SECTION_TEXTURES``), one
with the 3D texture lookups the node made before.  Both profile (each node finished
and timed with a GL timer query).  Prints per position the PlaneMask GPU times and
whether the two figures are identical, then the medians and their ratio.
"""
from __future__ import annotations

import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import arg, emit, machine  # noqa: E402

import numpy as np  # noqa: E402

import inkgraph  # noqa: E402
import inkgraph.nodes.plane_mask as plane_mask  # noqa: E402
from inkgraph import Executor, FrameRequest  # noqa: E402
from inkgraph.executor import parse_size  # noqa: E402
from inkgraph.resources import presets_root  # noqa: E402

WARMUP = 2


def main() -> None:
    args = [a for i, a in enumerate(sys.argv[1:], 1) if not a.startswith("--") and not sys.argv[i - 1].startswith("--")]
    path = Path(args[0]) if args else presets_root() / "fig01_in_situ.json"
    graph = inkgraph.load(path)
    frames = arg("frames", 8)
    size = parse_size(arg("size", "935x888"))
    ssaa = arg("ssaa", 0) or None
    masks = [n for n, s in graph.nodes.items() if s.type == "PlaneMask"]
    if not masks:
        raise SystemExit(f"error: {path}: no PlaneMask node")
    sides = {"3d": Executor(graph, profile=True), "section": Executor(graph, profile=True)}
    flag = {"3d": False, "section": True}
    gpu = {k: [] for k in sides}
    frame = {k: [] for k in sides}
    identical = 0
    for i in range(-WARMUP, frames):
        view = graph.view.model_copy(update={"azimuth": graph.view.azimuth + 360.0 * (i + 1) / frames})
        images = {}
        order = ("3d", "section") if i % 2 == 0 else ("section", "3d")
        for side in order:
            plane_mask.SECTION_TEXTURES = flag[side]
            ex = sides[side]
            t = time.perf_counter()
            images[side] = ex.render_array(FrameRequest.make(graph, size=size, ssaa=ssaa, view=view))
            dt = time.perf_counter() - t
            if i >= 0:
                frame[side].append(dt)
                gpu[side].append(sum(ex.stats[n].last_gpu for n in masks))
        same = bool(np.array_equal(images["3d"], images["section"]))
        if i >= 0:
            identical += same
            emit(bench="plane_mask", position=i, plane_mask_3d_ms=1000 * gpu["3d"][-1],
                 plane_mask_section_ms=1000 * gpu["section"][-1], identical=same,
                 differing_pixels=int(np.any(images["3d"] != images["section"], axis=-1).sum()))
    plane_mask.SECTION_TEXTURES = True
    for ex in sides.values():
        ex.release()
    m3, ms = statistics.median(gpu["3d"]), statistics.median(gpu["section"])
    f3, fs = statistics.median(frame["3d"]), statistics.median(frame["section"])
    emit(bench="plane_mask", graph=path.name, size=list(size), ssaa=ssaa or graph.settings.ssaa, frames=frames,
         plane_mask_3d_ms=1000 * m3, plane_mask_section_ms=1000 * ms, ratio=ms / m3,
         frame_3d_s=f3, frame_section_s=fs, frame_ratio=fs / f3,
         identical_positions=identical, **machine())


if __name__ == "__main__":
    main()
