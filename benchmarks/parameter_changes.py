"""Parameter changes in one process: what a user dragging sliders costs in memory.

    python benchmarks/parameter_changes.py [GRAPH] [--changes 200] [--size 320x304] [--mix all|smooth]

Changes numeric parameters of a preset through the Python API (``Graph.set_param``
then ``Graph.render``), one change a frame, cycling through the smoothing and
threshold of the iso-surface and of the cut and the spacing of the hatching (fig07:
five knobs, so changes 10 and 200 fall on the same point of the cycle; ``--mix
smooth``: the cut's and the surface's smoothing alone).  Prints resident
memory (RSS, after a garbage collection) and the GL object census after change 10
and at the end.  The target (issue 16): at most 200 MB of RSS growth after the
first 10 changes, and the census back at its value after the first 10.
"""
from __future__ import annotations

import gc
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import arg, emit, machine  # noqa: E402

import inkgraph  # noqa: E402
from inkgraph.executor import parse_size  # noqa: E402
from inkgraph.resources import presets_root  # noqa: E402


def rss_mb() -> float:
    gc.collect()
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024.0
    return float("nan")


def changes(graph, mix: str):
    """An endless cycle of ``(NODE.PARAM, value)``: each value differs from the last."""
    types = {nid: spec.type for nid, spec in graph.nodes.items()}
    knobs = []
    for nid, t in types.items():
        if t in ("IsoExtract", "PlaneMask"):
            knobs.append((f"{nid}.smooth", lambda i: 0.3 + 0.05 * (i % 37)))
            if mix == "all":
                base = float(graph.nodes[nid].params.get("threshold", 60.0))
                knobs.append((f"{nid}.threshold", lambda i, b=base: b - 5 + 0.25 * (i % 41)))
        elif mix == "all" and t == "HatchLayer":
            knobs.append((f"{nid}.spacing", lambda i: 5.0 + 0.1 * (i % 29)))
    if not knobs:
        raise SystemExit(f"{graph.title!r}: no IsoExtract or PlaneMask to change")
    i = 0
    while True:
        name, value = knobs[i % len(knobs)]
        yield name, value(i)
        i += 1


def main() -> None:
    args = [a for a in sys.argv[1:] if not a.startswith("--") and not a[:1].isdigit() and a not in ("all", "smooth")]
    path = Path(args[0]) if args else presets_root() / "fig07_stipple_gray_matter.json"
    n = arg("changes", 200)
    size = parse_size(arg("size", "320x304"))
    mix = arg("mix", "all")
    graph = inkgraph.load(path)
    graph.render(size=size, ssaa=1)
    emit(bench="parameter_changes", graph=path.name, change=0, rss_mb=rss_mb(), **graph.executor.gl_objects())
    at10 = None
    for i, (target, value) in enumerate(changes(graph, mix)):
        if i == n:
            break
        graph.set_param(target, value)
        graph.render(size=size, ssaa=1)
        if i + 1 == 10:
            at10 = (rss_mb(), graph.executor.gl_objects())
            emit(bench="parameter_changes", graph=path.name, change=10, rss_mb=at10[0], **at10[1])
    end = (rss_mb(), graph.executor.gl_objects())
    emit(bench="parameter_changes", graph=path.name, change=n, rss_mb=end[0], **end[1])
    if at10:
        emit(bench="parameter_changes", graph=path.name, mix=mix, changes=n, rss_growth_mb=end[0] - at10[0],
             gl_objects_same=end[1] == at10[1], target_growth_mb=200, **machine())


if __name__ == "__main__":
    main()
