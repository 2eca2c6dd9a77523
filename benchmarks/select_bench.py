"""StreamlineSelect on 10^6 streamlines (issue 18: "works on 10^6 streamlines in under a second").

    python benchmarks/select_bench.py [--n 1000000] [--repeat 5]

Alternates the selection with a baseline that reads every point once (the squared
distance of each point to the sphere's centre, which any region test must compute),
so the ratio says how many passes over the points the selection costs, whatever the
machine's speed at the moment.  Prints one JSON line per measurement.
"""
from __future__ import annotations

import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import arg, emit  # noqa: E402


def main() -> int:
    from inkgraph.nodes import StreamlineSelect
    from inkgraph.nodes.select import select_streamlines
    from inkgraph.values import StreamlinesData

    n = int(arg("n", 1_000_000))
    repeat = int(arg("repeat", 5))
    m = 10
    rng = np.random.default_rng(0)
    start = rng.uniform(-60, 60, (n, 1, 3)).astype(np.float32)
    step = rng.normal(size=(n, 1, 3)).astype(np.float32) * 3
    pts = (start + step * np.arange(m, dtype=np.float32)[None, :, None]).reshape(-1, 3)
    lengths = np.full(n, m, np.int64)
    s = StreamlinesData(pts, StreamlinesData.offsets_of(lengths), lengths)
    params = StreamlineSelect({
        "regions": [{"center": [0, 0, 0], "radius": 30},
                    {"shape": "box", "mode": "exclude", "min": [10, 10, 10], "max": [30, 30, 30]}],
        "min_length": 10, "max_length": 60,
        "slab": {"point": [0, 0, 0], "normal": [0, 0, 1], "thickness": 40}}).params

    def baseline():
        return float((np.einsum("ij,ij->i", pts, pts) < 900.0).sum())

    select_streamlines(params, s)            # fresh memory pages, once
    sel, base = [], []
    for _ in range(repeat):                  # alternating both sides
        t = time.perf_counter(); out = select_streamlines(params, s); sel.append(time.perf_counter() - t)
        t = time.perf_counter(); baseline(); base.append(time.perf_counter() - t)
    emit(bench="streamline_select", streamlines=n, points=int(pts.shape[0]), kept=int(out.n_streamlines),
         select_median_s=statistics.median(sel), select_min_s=min(sel),
         baseline_median_s=statistics.median(base),
         ratio=statistics.median(sel) / statistics.median(base))
    return 0


if __name__ == "__main__":
    sys.exit(main())
