"""Scale: 100 000 and 1 000 000 streamlines, loaded and drawn by FiberRender.

    python benchmarks/scale_bench.py [--sizes 100000,1000000] [--frames 5] [--warmup 2] [--size 935x888] [--keep DIR]

Writes each tractogram with make_tractogram.py (the bundled 750 replicated with
jitter, TRX float16) into a temporary folder, then measures each in a fresh process
(so peak memory is that size's alone):

``load_s``     reading the file (``inkgraph.readers.read_streamlines``, no cache);
``cold_s``     the first frame of StreamlinesSource -> FiberRender: upload plus a frame;
``median_s``   an orbit frame (azimuth steps of 360/FRAMES after WARMUP frames),
               the fibers texture read back each frame, at full detail (a final render);
``preview_median_s``  the same orbit as interactive preview frames (the editor's):
               FiberRender's level of detail draws ``lod_segments_drawn`` of the
               ``segments``, whole streamlines evenly spread;
``peak_rss_mb``  the process's peak resident memory (``ru_maxrss``), GL driver included;
``inked_fraction``  pixels of line core in the last frame (a check that it drew).

One JSON line per size.  Targets: 100 000 at >= 1 fps (reported for final and preview
frames); 1 000 000 with peak memory < 4 GB.
"""
from __future__ import annotations

import json
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
from _common import arg, emit  # noqa: E402



def fiber_graph(path: str):
    """StreamlinesSource -> FiberRender, output ``fibers.fibers``."""
    from inkgraph import Graph

    g = Graph(output="fibers.fibers")
    g.add_node("tracts", "StreamlinesSource", {"path": str(path)})
    g.add_node("fibers", "FiberRender", {})
    g.connect("tracts.streamlines", "fibers.streamlines")
    return g


def measure(path: Path, size: tuple[int, int], frames: int, warmup: int = 2) -> dict:
    """Load and orbit ``path`` in this process; see the module docstring."""
    from inkgraph import Executor, FrameRequest
    from inkgraph.gpu import get_runtime
    from inkgraph.readers import _CACHE, read_streamlines

    rt = get_runtime()
    t = time.perf_counter()
    s = read_streamlines(path)
    load = time.perf_counter() - t
    n, points = s.n_streamlines, len(s.points)
    del s
    _CACHE.clear()  # the source node reads it again, as a graph would from a cold start
    graph = fiber_graph(str(path))
    t = time.perf_counter()
    ex = Executor(graph)
    ex.render_array(FrameRequest(size, graph.view))
    cold = time.perf_counter() - t

    def orbit(preview: bool):
        times = []
        for i in range(-warmup, frames):
            view = graph.view.model_copy(update={"azimuth": graph.view.azimuth + 360.0 * (i + 1) / frames})
            t = time.perf_counter()
            img = ex.render_array(FrameRequest(size, view, preview=preview))
            dt = time.perf_counter() - t
            if i >= 0:
                times.append(dt)
        return times, float((img[..., 0] >= 128).mean())  # r: line core

    times, inked = orbit(False)
    preview_times, preview_inked = orbit(True)
    lines = ex.render(FrameRequest(size, graph.view), ["tracts.streamlines"])["tracts.streamlines"]
    drawn = ex.node("fibers").drawn_segments(lines, preview=True)
    ex.release()
    med, pmed = statistics.median(times), statistics.median(preview_times)
    return {
        "streamlines": n,
        "points": points,
        "file_mb": path.stat().st_size / 2**20,
        "size": list(size),
        "load_s": load,
        "cold_s": cold,
        "frames": frames,
        "warmup": warmup,
        "median_s": med,
        "min_s": min(times),
        "fps": 1.0 / med,
        "inked_fraction": inked,
        "segments": lines.n_segments,
        "lod_segments_drawn": drawn,
        "preview_median_s": pmed,
        "preview_fps": 1.0 / pmed,
        "preview_inked_fraction": preview_inked,
        "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0,
        "gl_renderer": rt.renderer,
    }


def main() -> None:
    from inkgraph.executor import parse_size

    size = parse_size(arg("size", "935x888"))
    frames = arg("frames", 5)
    warmup = arg("warmup", 2)
    if "--measure" in sys.argv:  # the child: one size, one process
        print(json.dumps(measure(Path(arg("measure", "")), size, frames, warmup)), flush=True)
        return
    from make_tractogram import make_tractogram

    sizes = [int(x) for x in arg("sizes", "100000,1000000").split(",")]
    keep = arg("keep", "")
    with tempfile.TemporaryDirectory(prefix="inkgraph_scale_") as tmp:
        folder = Path(keep or tmp)
        for n in sizes:
            path = folder / f"tractogram_{n}.trx"
            t = time.perf_counter()
            if not path.exists():
                make_tractogram(n, path)
            made = time.perf_counter() - t
            env = dict(os.environ, PYTHONPATH=os.pathsep.join(filter(None, [str(HERE.parent), os.environ.get("PYTHONPATH", "")])))
            cmd = [sys.executable, str(Path(__file__).resolve()), "--measure", str(path), "--size", f"{size[0]}x{size[1]}", "--frames", str(frames), "--warmup", str(warmup)]
            out = subprocess.run(cmd, env=env, capture_output=True, text=True)
            if out.returncode != 0:
                emit(bench="scale", streamlines=n, error=out.stderr.strip().splitlines()[-1] if out.stderr.strip() else f"exit {out.returncode}")
                continue
            r = json.loads(out.stdout.strip().splitlines()[-1])
            target = {"fps_target": 1.0, "fps_met": r["fps"] >= 1.0, "preview_fps_met": r["preview_fps"] >= 1.0} if n == 100_000 else {}
            if n == 1_000_000:
                target = {"peak_rss_target_mb": 4096, "peak_rss_met": r["peak_rss_mb"] < 4096}
            emit(bench="scale", make_s=made, **r, **target)


if __name__ == "__main__":
    main()
