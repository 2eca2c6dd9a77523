"""Frames per second of a turntable rendered by ``inkgraph animate``, per worker count.

    PYTHONPATH=$PWD python3 benchmarks/batch_bench.py [--graph G] [--frames 36]
        [--size WxH] [--ssaa N] [--workers 1 2] [--out video.mp4] [--json FILE]

For each worker count, a fresh local cluster renders the frames and writes the
video; reported are the cluster's start-up, the frames per second once it was up
(submission to last frame) and end to end (start-up and encoding included).  All
numbers come from this machine; with Mesa llvmpipe each worker's rasteriser gets
cores / workers threads, so more workers trade threads inside a frame for frames
in parallel.  The graph is the hatched brain until the fibers issue's fig01
preset exists.
"""
from __future__ import annotations

import argparse
import json
import platform
import sys
import tempfile
import time
from pathlib import Path

from inkgraph.animate import animate
from inkgraph.resources import presets_root


def bench(graph: str, frames: int, size: str | None, ssaa: int | None, workers: int, out: Path) -> dict:
    t0 = time.perf_counter()
    report = animate(graph, str(out), frames=frames, turntable=360.0, size=size, ssaa=ssaa, workers=workers, force=True, quiet=True)
    total = time.perf_counter() - t0
    if report.exit_status != 0:
        raise SystemExit(f"error: {report.summary()}")
    return {
        "workers": workers,
        "frames": frames,
        "startup_s": report.startup_seconds,
        "render_s": report.render_seconds,
        "fps": report.jobs_per_second,
        "total_s": total,
        "fps_end_to_end": frames / total,
    }


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--graph", default=str(presets_root() / "hatched_brain.json"))
    p.add_argument("--frames", type=int, default=36)
    p.add_argument("--size", help="WxH (default: the graph's)")
    p.add_argument("--ssaa", type=int)
    p.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    p.add_argument("--out", help="video to write (default: a temporary .mp4)")
    p.add_argument("--json", help="also write the results here")
    args = p.parse_args(argv)
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for n in args.workers:
            out = Path(args.out) if args.out else Path(tmp) / f"turntable_{n}.mp4"
            rows.append(bench(args.graph, args.frames, args.size, args.ssaa, n, out))
    from inkgraph.graphfile import load_graph

    g = load_graph(args.graph)
    size = args.size or "x".join(map(str, g.settings.size))
    ssaa = args.ssaa or g.settings.ssaa
    print(f"{args.frames}-frame turntable of {Path(args.graph).name} at {size} (ssaa {ssaa}) on {platform.node()} ({platform.machine()})")
    print(f"{'workers':>7} {'start s':>8} {'render s':>9} {'fps':>6} {'total s':>8} {'fps all-in':>10}")
    for r in rows:
        print(f"{r['workers']:>7} {r['startup_s']:>8.2f} {r['render_s']:>9.2f} {r['fps']:>6.2f} {r['total_s']:>8.2f} {r['fps_end_to_end']:>10.2f}")
    if args.json:
        Path(args.json).write_text(json.dumps({"graph": args.graph, "size": size, "ssaa": ssaa, "results": rows}, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
