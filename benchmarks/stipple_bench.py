"""Stipple benchmark: the Wang tile set's build, and stipple generation plus drawing per frame.

Prints one JSON object per line:

- ``{"bench": "tile_set_build", ...}``: building the tile set from its seed (no cache).
- ``{"bench": "stipple_frame", ...}``: the `Stipple` node of the fig. 7 preset per frame,
  at 935x888 (the preset's supersampling 2: a 1870x1776 framebuffer) and at 2048x2048
  (supersampling 1), at several zooms; median over frames whose view differs slightly
  (each one re-runs the node).  ``total_ms`` is the node's time with the GPU finished
  (executor profiling), ``generate_ms`` the CPU choice of the dots, ``readback_ms`` the
  mask read back for culling, ``draw_ms`` the rest (upload and GL points).

Run from the repository root: ``PYTHONPATH=$PWD python3 benchmarks/stipple_bench.py``.
"""
from __future__ import annotations

import argparse
import json
import statistics
import time
from pathlib import Path

import inkgraph
from inkgraph.executor import Executor, FrameRequest
from inkgraph.nodes import wang_tiles

PRESET = Path(__file__).resolve().parent.parent / "graphs" / "fig07_stipple_gray_matter.json"


def bench_build(seed: int) -> dict:
    t0 = time.perf_counter()
    wang_tiles.build_tile_set(seed)
    return {"bench": "tile_set_build", "seed": seed, "tiles": wang_tiles.N_TILES, "points_per_tile": wang_tiles.N_POINTS,
            "seconds": round(time.perf_counter() - t0, 3)}


def bench_frames(size, ssaa: int, zoom: float, frames: int) -> dict:
    graph = inkgraph.load(PRESET)
    ex = Executor(graph, profile=True)
    base = graph.view.model_dump()
    node = ex.node("stipple")
    rows = []
    for i in range(frames + 1):          # the first frame warms caches (tile set, programs, volume upload)
        view = inkgraph.View(**{**base, "zoom": zoom, "azimuth": base["azimuth"] + 0.5 * i})
        ex.render(FrameRequest(tuple(size), view, ssaa))
        if i:
            total = ex.stats["stipple"].last_cpu
            run = node.last_run
            rows.append((total, run["generate_s"], run["readback_s"], run["dots"]))
    med = lambda k: statistics.median(r[k] for r in rows)  # noqa: E731
    total, gen, rb = med(0), med(1), med(2)
    out = {
        "bench": "stipple_frame",
        "size": list(size),
        "ssaa": ssaa,
        "framebuffer": [size[0] * ssaa, size[1] * ssaa],
        "zoom": zoom,
        "frames": frames,
        "dots": int(med(3)),
        "total_ms": round(1000 * total, 2),
        "generate_ms": round(1000 * gen, 2),
        "readback_ms": round(1000 * rb, 2),
        "draw_ms": round(1000 * (total - gen - rb), 2),
        "renderer": ex.runtime.renderer,
    }
    ex.release()
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--frames", type=int, default=3)
    ap.add_argument("--zooms", type=float, nargs="+", default=[1.25, 2.5, 5.0])
    ap.add_argument("--seed", type=int, default=1)
    args = ap.parse_args()
    print(json.dumps(bench_build(args.seed)), flush=True)
    for size, ssaa in (((935, 888), 2), ((2048, 2048), 1)):
        for zoom in args.zooms:
            print(json.dumps(bench_frames(size, ssaa, zoom, args.frames)), flush=True)


if __name__ == "__main__":
    main()
