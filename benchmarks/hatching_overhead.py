"""Cost of the whole hatching pipeline against a bare G-buffer pass of the same mesh.

    python benchmarks/hatching_overhead.py [GRAPH] [--frames 10] [--size 935x888]

Orbits the camera; times (a) the graph's figure and (b) its GBuffer output alone,
taking turns at each camera position, each waited for with glFinish and not read
back (a float G-buffer read back would cost more than the figure's 8-bit image).  Reports the ratio of the medians and the
median of the ratios taken at each camera position.  Target: (a) <= 1.5 x (b).
"""
from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import arg, emit, machine  # noqa: E402

import statistics  # noqa: E402
import time  # noqa: E402

import inkgraph  # noqa: E402
from inkgraph import Executor, FrameRequest  # noqa: E402
from inkgraph.executor import parse_size  # noqa: E402
from inkgraph.resources import presets_root  # noqa: E402


def orbit(executors, graph, outputs, size, frames, ssaa):
    """Frame times of each (executor, output) pair over one orbit, interleaved.

    The pairs take turns at every camera position, so a slow spell of the machine
    (a shared VM) falls on both alike; each has its own executor, so neither reuses
    the other's cached G-buffer.
    """
    times = [[] for _ in executors]
    for i in range(frames + 1):
        view = graph.view.model_copy(update={"azimuth": graph.view.azimuth + 360.0 * i / frames})
        req = FrameRequest.make(graph, size=size, view=view, ssaa=ssaa)
        for k, (ex, output) in enumerate(zip(executors, outputs)):
            t = time.perf_counter()
            ex.render(req, [output])
            ex.runtime.ctx.finish()
            if i:  # the first frame warms up
                times[k].append(time.perf_counter() - t)
    return times


def main() -> None:
    args = [a for a in sys.argv[1:] if not a.startswith("--") and not a[0].isdigit()]
    path = Path(args[0]) if args else presets_root() / "fig06_ssao_hatching.json"
    frames = arg("frames", 10)
    size = parse_size(arg("size", "935x888"))
    graph = inkgraph.load(path)
    gb = next(n for n, s in graph.nodes.items() if s.type == "GBuffer")
    ssaa = graph.settings.ssaa
    full_t, bare_t = orbit([Executor(graph), Executor(graph)], graph, [graph.output, f"{gb}.gbuffer"], size, frames, ssaa)
    full, bare = statistics.median(full_t), statistics.median(bare_t)
    # the ratio at each camera position (the two frames taken back to back), then its median
    paired = statistics.median(f / b for f, b in zip(full_t, bare_t))
    m = machine()
    emit(bench="hatching_overhead", graph=path.name, what="figure", size=list(size), ssaa=ssaa, median_s=full, fps=1 / full, **m)
    emit(bench="hatching_overhead", graph=path.name, what="bare_gbuffer", size=list(size), ssaa=ssaa, median_s=bare, fps=1 / bare, **m)
    emit(bench="hatching_overhead", graph=path.name, ratio=full / bare, paired_ratio=paired, target=1.5, **m)


if __name__ == "__main__":
    main()
