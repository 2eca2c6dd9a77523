"""Steady state: render a preset many times in one process, moving the camera each time.

    python benchmarks/steady_state.py [GRAPH] [--frames 1000] [--size 935x888]

Prints resident memory (RSS) and the GL object census after frame 50 and at the end;
the target is the final RSS within 10 % of the frame-50 value and no growth in GL
objects.
"""
from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import arg, emit, machine  # noqa: E402

import inkgraph  # noqa: E402
from inkgraph import Executor, FrameRequest  # noqa: E402
from inkgraph.executor import parse_size  # noqa: E402
from inkgraph.resources import presets_root  # noqa: E402


def rss_mb() -> float:
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024.0
    return float("nan")


def main() -> None:
    args = [a for a in sys.argv[1:] if not a.startswith("--") and not a[:1].isdigit()]
    default = presets_root() / "fig01_in_situ.json"
    path = Path(args[0]) if args else (default if default.exists() else presets_root() / "fig10_halo_see_through.json")
    frames = arg("frames", 1000)
    size = parse_size(arg("size", "935x888"))
    graph = inkgraph.load(path)
    ex = Executor(graph)
    at50 = None
    for i in range(frames):
        view = graph.view.model_copy(update={"azimuth": graph.view.azimuth + (i * 7.3) % 360, "elevation": (i * 3.1) % 60 - 30})
        ex.render_array(FrameRequest.make(graph, size=size, view=view, ssaa=1))
        if i + 1 == 50:
            at50 = (rss_mb(), ex.gl_objects())
            emit(bench="steady_state", graph=path.name, frame=50, rss_mb=at50[0], **at50[1])
    end = (rss_mb(), ex.gl_objects())
    emit(bench="steady_state", graph=path.name, frame=frames, rss_mb=end[0], **end[1])
    if at50:
        emit(bench="steady_state", graph=path.name, rss_growth=end[0] / at50[0] - 1, gl_objects_same=end[1] == at50[1], target_growth=0.10, **machine())


if __name__ == "__main__":
    main()
