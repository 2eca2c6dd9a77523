"""Every measurement of issue 20 in one go, for a GPU machine: one JSON document.

    python benchmarks/gpu_suite.py [--quick] [--budget 300] [--only fig01,print,...] [--keep DIR]

Meant to run in at most 5 minutes on a GPU (``--budget`` seconds in all: a section
that would start after the budget is spent is reported as skipped, and each child
gets what is left as its time limit).  ``--quick`` runs the same sections at small
sizes and counts (under about 2 minutes on a 2-core llvmpipe VM), so that the
script itself is tested (tests/test_bench_scripts.py).  Each section runs in its own
process (peak memory is that section's alone) and prints nothing but its JSON; the
suite prints ONE JSON document on stdout:

``renderer``, ``driver``  GL_RENDERER and GL_VERSION of inkgraph's context;
``machine``               host, CPU, cores;
``sections``              one entry per section, each with ``seconds`` (wall time
                          of its process) and either its measurements or ``error``
                          (the last line of its stderr) or ``skipped``.

Sections (full size; ``--quick`` sizes in brackets):

``fig01``       fig01 orbit at the preset's quality (its ssaa) at 935x888 and
                1920x1080 [200x190, 256x144]: cold frame, median orbit frame, fps,
                the GPU time per node of the last frame (``inkgraph bench``'s timer);
                targets 300 fps at 935x888 on an H100-class GPU.
``quality``     fig01 and fig06 at 935x888 [160x152]: the mean absolute gray
                difference (0-1, gray = mean of R, G, B) of the preset's default
                render to a 4x4-supersampled render of the same graph (antialias
                "ssaa": supersampling alone), and of its 2x2 render and its ssaa 1
                render with analytic anti-aliasing; the issue's limits are
                1.15 x 0.0132 (fig01) and 1.15 x 0.0101 (fig06), its 2x2 figures;
                and fig11b_print at 888x888 [152x152], whose default (ssaa 1) must
                be as close to its 4x4 print as its own 2x2 print is (within 15 %).
``print``       fig11b_print 2048x2048 [128x128] at its ssaa, the TIFF written, with
                the view-independent nodes cached, against the bare (2x) G-buffer
                pass with an RGBA8 read-back (target <= 3x): 4096x4096 for 2048x2048
                whatever ssaa the print takes (the size its old 2x2 supersampling drew).
``big_print``   an 8192x8192 [512x512] print of the same graph at its ssaa (tiled
                where the framebuffer exceeds the GPU's limit), the TIFF written,
                cold and then warm (target under 1 s on a GPU).
``streamlines`` fig10 (surface, hatching and haloed fibers) with 10^5 [1 000]
                streamlines, final frames at 935x888 [200x190] (target >= 1 fps),
                and 10^6 [5 000]: the cold first frame, the final orbit frame
                (targets: a final frame in at most 5 s, 30 fps on a GPU) and the
                process's peak memory (target under 4 GB).  The tractograms are
                written by make_tractogram.py (``--keep DIR`` reuses them).
``editor``      the editor's path (benchmarks/editor_latency.py) on fig01 at
                935x888 [200x190]: a hatch-parameter change to its preview (target
                under 50 ms) and a 60 Hz orbit drag's previews a second (target 10).
``steady``      1 000 [20] fig01 frames at 935x888 [120x114] with the camera moving:
                resident memory and the GL object census after a tenth of them and
                at the end (flat), and the same view rendered twice is identical.
"""
from __future__ import annotations

import json
import os
import platform
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
from _common import arg  # noqa: E402

SECTIONS = ("fig01", "quality", "print", "big_print", "streamlines", "editor", "steady")

FULL = {
    "fig01_sizes": [(935, 888), (1920, 1080)], "fig01_frames": 30,
    "quality_size": (935, 888),
    "print_size": (2048, 2048), "print_repeat": 3, "big_print": (8192, 8192),
    "sl_counts": (100_000, 1_000_000), "sl_size": (935, 888), "sl_frames": 5,
    "editor_size": (935, 888), "editor_steps": 20, "editor_drag_s": 3.0,
    "steady_frames": 1000, "steady_size": (935, 888),
}
QUICK = {
    "fig01_sizes": [(200, 190), (256, 144)], "fig01_frames": 2,
    "quality_size": (160, 152),
    "print_size": (128, 128), "print_repeat": 1, "big_print": (512, 512),
    "sl_counts": (1_000, 5_000), "sl_size": (200, 190), "sl_frames": 2,
    "editor_size": (200, 190), "editor_steps": 3, "editor_drag_s": 1.0,
    "steady_frames": 20, "steady_size": (120, 114),
}
WARMUP = 2
QUALITY_LIMITS = {"fig01_in_situ.json": 0.0132 * 1.15, "fig06_ssao_hatching.json": 0.0101 * 1.15}


def _preset(name: str) -> Path:
    from inkgraph.resources import presets_root

    return presets_root() / name


def _peak_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def _rss_mb() -> float:
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024.0
    return float("nan")


def _orbit(ex, graph, size, frames: int, ssaa=None, warmup: int = WARMUP) -> list[float]:
    """Frame times of an orbit (azimuth steps of 360/frames) after ``warmup`` frames."""
    from inkgraph import FrameRequest

    times = []
    for i in range(-warmup, frames):
        view = graph.view.model_copy(update={"azimuth": graph.view.azimuth + 360.0 * (i + 1) / frames})
        t = time.perf_counter()
        ex.render_array(FrameRequest.make(graph, size=size, ssaa=ssaa, view=view))
        if i >= 0:
            times.append(time.perf_counter() - t)
    return times


def _times(times: list[float]) -> dict:
    med = statistics.median(times)
    return {"frames": len(times), "median_s": med, "min_s": min(times), "fps": 1.0 / med}


# ---------------------------------------------------------------------- sections
def section_fig01(c: dict) -> dict:
    import inkgraph
    from inkgraph import Executor, FrameRequest

    graph = inkgraph.load(_preset("fig01_in_situ.json"))
    out = {"graph": "fig01_in_situ.json", "ssaa": graph.settings.ssaa, "target_fps_935x888_gpu": 300}
    for size in c["fig01_sizes"]:
        ex = Executor(graph)
        t = time.perf_counter()
        ex.render_array(FrameRequest.make(graph, size=size))
        cold = time.perf_counter() - t
        r = {"size": list(size), "cold_s": cold, **_times(_orbit(ex, graph, size, c["fig01_frames"]))}
        ex.release()
        # where the time goes: a few more orbit frames with each node finished and timed
        # (GL timer queries), apart from the frames above so they do not slow those
        prof = Executor(graph, profile=True)
        _orbit(prof, graph, size, 2, warmup=1)
        prof.reset_stats()
        _orbit(prof, graph, size, 3, warmup=0)
        r["gpu_ms_per_node"] = {nid: round(1000 * st.gpu_time / st.runs, 3) for nid, st in prof.stats.items() if st.runs}
        prof.release()
        out[f"{size[0]}x{size[1]}"] = r
    return out


def _gray(img):
    import numpy as np

    return img[..., :3].astype(np.float64).mean(axis=-1) / 255.0


def section_quality(c: dict) -> dict:
    import numpy as np

    import inkgraph
    from inkgraph import Executor, FrameRequest

    size = c["quality_size"]
    out = {"size": list(size), "gray": "mean of R, G, B over 255", "reference": "ssaa 4, antialias ssaa (supersampling alone)"}
    for name, limit in QUALITY_LIMITS.items():
        graph = inkgraph.load(_preset(name))
        ex = Executor(graph)

        def render(**kw):
            return ex.render_array(FrameRequest.make(graph, size=size, **kw))

        default = render()
        ref = _gray(render(ssaa=4, antialias="ssaa"))
        s = graph.settings
        two = default if (s.ssaa, s.antialias) == (2, "ssaa") else render(ssaa=2, antialias="ssaa")
        analytic = default if (s.ssaa, s.antialias) == (1, "analytic") else render(ssaa=1, antialias="analytic")
        ex.release()
        diff = float(np.abs(_gray(default) - ref).mean())
        out[name] = {"ssaa": s.ssaa, "antialias": s.antialias, "mean_abs_gray_diff": diff, "limit": limit,
                     "met": diff <= limit if tuple(size) == (935, 888) else None,
                     "ssaa2_mean_abs_gray_diff": float(np.abs(_gray(two) - ref).mean()),
                     "ssaa1_analytic_mean_abs_gray_diff": float(np.abs(_gray(analytic) - ref).mean())}
    # the print renders at ssaa 1 since it is closer to the 4x4 print than 2x2 is (a
    # thresholded 2x2 block needs three inked samples): its limit is this run's own 2x2
    graph = inkgraph.load(_preset("fig11b_print.json"))
    ex = Executor(graph)
    psize = (size[1], size[1])

    def grays(**kw):
        return _gray(ex.render_array(FrameRequest.make(graph, size=psize, **kw)))

    ref = grays(ssaa=4, antialias="ssaa")
    default, two = grays(), grays(ssaa=2, antialias="ssaa")
    ex.release()
    diff, diff2 = float(np.abs(default - ref).mean()), float(np.abs(two - ref).mean())
    out["fig11b_print.json"] = {"size": list(psize), "ssaa": graph.settings.ssaa, "antialias": graph.settings.antialias,
                                "mean_abs_gray_diff": diff, "ssaa2_mean_abs_gray_diff": diff2, "limit": 1.15 * diff2,
                                "met": diff <= 1.15 * diff2, "ink": float((default < 0.5).mean()),
                                "ssaa2_ink": float((two < 0.5).mean()), "ssaa4_ink": float((ref < 0.5).mean())}
    return out


def section_print(c: dict) -> dict:
    import inkgraph
    from inkgraph import Executor, FrameRequest
    from inkgraph.imageio import write_image

    graph = inkgraph.load(_preset("fig11b_print.json"))
    size, ssaa, repeat = c["print_size"], graph.settings.ssaa, c["print_repeat"]
    tmp = Path(tempfile.mkdtemp(prefix="inkgraph_suite_print_"))
    ex = Executor(graph)
    gb = next(n for n, s in graph.nodes.items() if s.type == "GBuffer")
    step = iter(range(1, 10_000))

    def view():
        return graph.view.model_copy(update={"azimuth": graph.view.azimuth + 0.5 * next(step)})

    def med(fn) -> float:
        fn()
        ts = []
        for _ in range(repeat):
            t = time.perf_counter()
            fn()
            ts.append(time.perf_counter() - t)
        return statistics.median(ts)

    def warm():
        req = FrameRequest.make(graph, size=size, ssaa=ssaa, view=view())
        write_image(tmp / "print.tif", ex.render_array(req), dpi=req.dpi)

    # the yardstick: the G-buffer at twice the print's size a side (4096x4096 for
    # 2048x2048, what the print's old 2x2 supersampling drew), whatever ssaa it takes now
    big = (size[0] * 2, size[1] * 2)
    rgba8 = ex.runtime.ctx.texture(big, 4, dtype="f1")

    def bare():
        ex.render(FrameRequest.make(graph, size=big, ssaa=1, view=view()), [f"{gb}.gbuffer"])
        ex.runtime.ctx.finish()
        rgba8.read()

    # taking turns, twice, so a slow spell falls on both
    warm_s, bare_s = [], []
    for _ in range(2):
        warm_s.append(med(warm))
        bare_s.append(med(bare))
    rgba8.release()
    w, b = statistics.median(warm_s), statistics.median(bare_s)
    out = {"graph": "fig11b_print.json", "size": list(size), "ssaa": ssaa, "print_warm_s": w, "bare_s": b,
           "bare_gbuffer": list(big), "ratio": w / b, "target": 3.0, "met": w / b <= 3.0,
           "file_bytes": (tmp / "print.tif").stat().st_size}
    ex.release()
    for f in tmp.iterdir():
        f.unlink()
    tmp.rmdir()
    return out


def section_big_print(c: dict) -> dict:
    """The 8192x8192 print in a process of its own (its memory is the largest)."""
    import inkgraph
    from inkgraph import Executor, FrameRequest
    from inkgraph.imageio import write_image

    graph = inkgraph.load(_preset("fig11b_print.json"))
    tmp = Path(tempfile.mkdtemp(prefix="inkgraph_suite_big_"))
    ex = Executor(graph)
    bsize = c["big_print"]
    times = []
    for k in range(2):   # the first with the view-independent nodes cold, then warm
        view = graph.view.model_copy(update={"azimuth": graph.view.azimuth + 0.5 * (k + 1)})
        req = FrameRequest.make(graph, size=bsize, view=view)
        t = time.perf_counter()
        write_image(tmp / "big.tif", ex.render_array(req), dpi=req.dpi)
        times.append(time.perf_counter() - t)
    limit = ex.framebuffer_limit
    ex.release()
    fw, fh = req.framebuffer_size
    out = {"graph": "fig11b_print.json", "size": list(bsize), "ssaa": req.ssaa, "framebuffer": [fw, fh],
           "tiled": fw > limit or fh > limit, "first_s": times[0], "warm_s": times[1],
           "file_bytes": (tmp / "big.tif").stat().st_size, "target_s_gpu": 1.0, "peak_rss_mb": _peak_mb()}
    for f in tmp.iterdir():
        f.unlink()
    tmp.rmdir()
    return out


def section_streamlines_one(c: dict, path: Path) -> dict:
    """One tractogram in fig10, in this process (peak memory is its own)."""
    import inkgraph
    from inkgraph import Executor, FrameRequest

    graph = inkgraph.load(_preset("fig10_halo_see_through.json"))
    src = next(n for n, s in graph.nodes.items() if s.type == "StreamlinesSource")
    graph.set_param(f"{src}.path", str(path))
    size = c["sl_size"]
    ex = Executor(graph)
    t = time.perf_counter()
    img = ex.render_array(FrameRequest.make(graph, size=size))
    cold = time.perf_counter() - t
    times = _orbit(ex, graph, size, c["sl_frames"], warmup=1)
    ex.release()
    return {"size": list(size), "ssaa": graph.settings.ssaa, "cold_s": cold, **_times(times),
            "inked_fraction": float((_gray(img) < 0.5).mean()), "peak_rss_mb": _peak_mb()}


def section_streamlines(c: dict, keep: str, deadline: float) -> dict:
    from make_tractogram import make_tractogram

    folder = Path(keep or tempfile.mkdtemp(prefix="inkgraph_suite_trx_"))
    folder.mkdir(parents=True, exist_ok=True)
    out = {"graph": "fig10_halo_see_through.json"}
    try:
        for n in c["sl_counts"]:
            path = folder / f"tractogram_{n}.trx"
            t = time.perf_counter()
            if not path.exists():
                make_tractogram(n, path)
            made = time.perf_counter() - t
            r = _child(["--streamlines-file", str(path)], deadline)
            r["streamlines"] = n
            r["make_s"] = made
            out[str(n)] = r
    finally:
        if not keep:
            for f in folder.iterdir():
                f.unlink()
            folder.rmdir()
    big, small = out.get(str(c["sl_counts"][1]), {}), out.get(str(c["sl_counts"][0]), {})
    if "fps" in small:
        small.update(target_fps=1.0, met=small["fps"] >= 1.0)
    if "fps" in big:
        big.update(target_frame_s=5.0, met_frame=big["median_s"] <= 5.0, target_peak_mb=4096,
                   met_memory=big["peak_rss_mb"] < 4096, target_fps_gpu=30)
    return out


def section_editor(c: dict) -> dict:
    from editor_latency import run

    rep = run(_preset("fig01_in_situ.json"), None, c["editor_size"], 1, c["editor_steps"], c["editor_drag_s"])
    orbit = rep["orbit_drag"]["preview"]
    change = rep["change_to_preview"]
    return {
        "graph": "fig01_in_situ.json", "size": rep["size"], "ssaa": rep["ssaa"], "param": rep["param"],
        "change_to_preview_ms": change["median_ms"], "change_p90_ms": change["p90_ms"], "target_change_ms": 50,
        "orbit_previews_per_s": orbit["previews_shown"] / orbit["seconds"], "target_previews_per_s": 10,
        "orbit_full_detail_previews_per_s": rep["orbit_drag"]["full"]["previews_shown"] / rep["orbit_drag"]["full"]["seconds"],
        # drag frames drawn at the preview's own size (policy.FULL_DETAIL_DRAG), taking turns with the above
        "orbit_previews_per_s_at_preview_size": rep["orbit_drag"]["preview_before"]["previews_per_s"],
        "orbit_drawn_size": rep["orbit_drag"]["preview"]["drawn_size"],
        "runs_during_changes": rep["runs_during_changes"],
    }


def section_steady(c: dict) -> dict:
    import numpy as np

    import inkgraph
    from inkgraph import Executor, FrameRequest

    graph = inkgraph.load(_preset("fig01_in_situ.json"))
    size, frames = c["steady_size"], c["steady_frames"]
    ex = Executor(graph)
    first = max(1, frames // 10)
    at = None
    t = time.perf_counter()
    for i in range(frames):
        view = graph.view.model_copy(update={"azimuth": graph.view.azimuth + (i * 7.3) % 360, "elevation": (i * 3.1) % 60 - 30})
        ex.render_array(FrameRequest.make(graph, size=size, view=view))
        if i + 1 == first:
            at = (_rss_mb(), ex.gl_objects())
    seconds = time.perf_counter() - t
    end = (_rss_mb(), ex.gl_objects())
    a = ex.render_array(FrameRequest.make(graph, size=size))
    b = ex.render_array(FrameRequest.make(graph, size=size))
    ex.release()
    fresh = Executor(graph)
    c2 = fresh.render_array(FrameRequest.make(graph, size=size))
    fresh.release()
    return {"graph": "fig01_in_situ.json", "size": list(size), "frames": frames, "seconds": seconds,
            "rss_mb_first": at[0], "rss_mb_end": end[0], "rss_growth": end[0] / at[0] - 1, "target_growth": 0.10,
            "gl_objects_first": at[1], "gl_objects_end": end[1], "gl_objects_same": at[1] == end[1],
            "deterministic": bool(np.array_equal(a, b) and np.array_equal(a, c2))}


# ---------------------------------------------------------------------- driver
def _child(extra: list[str], deadline: float) -> dict:
    left = deadline - time.monotonic()
    if left < 5:
        return {"skipped": "the suite's time budget was spent"}
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(filter(None, [str(HERE.parent), os.environ.get("PYTHONPATH", "")])))
    cmd = [sys.executable, str(Path(__file__).resolve()), *extra] + (["--quick"] if "--quick" in sys.argv else [])
    t = time.perf_counter()
    try:
        out = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=left)
    except subprocess.TimeoutExpired:
        return {"error": f"ran past the suite's budget ({left:.0f} s left when it started)", "seconds": time.perf_counter() - t}
    seconds = time.perf_counter() - t
    if out.returncode != 0:
        lines = out.stderr.strip().splitlines()
        return {"error": lines[-1] if lines else f"exit {out.returncode}", "seconds": seconds}
    r = json.loads(out.stdout.strip().splitlines()[-1])
    r.setdefault("seconds", seconds)
    return r


def _gl() -> dict:
    from inkgraph.gpu import get_runtime

    rt = get_runtime()
    return {"renderer": rt.renderer, "driver": rt.ctx.info.get("GL_VERSION"), "vendor": rt.ctx.info.get("GL_VENDOR")}


def main() -> None:
    c = QUICK if "--quick" in sys.argv else FULL
    if "--section" in sys.argv:   # a child: one section, one JSON line
        name = arg("section", "")
        fn = {"fig01": section_fig01, "quality": section_quality, "print": section_print, "big_print": section_big_print,
              "editor": section_editor, "steady": section_steady}[name]
        print(json.dumps(fn(c)), flush=True)
        return
    if "--streamlines-file" in sys.argv:
        print(json.dumps(section_streamlines_one(c, Path(arg("streamlines-file", "")))), flush=True)
        return
    budget = arg("budget", 300.0)
    only = [s for s in arg("only", ",".join(SECTIONS)).split(",") if s]
    unknown = [s for s in only if s not in SECTIONS]
    if unknown:
        print(f"error: --only: unknown section {unknown[0]!r} (known: {', '.join(SECTIONS)})", file=sys.stderr)
        raise SystemExit(2)
    t0 = time.monotonic()
    deadline = t0 + budget
    doc = {"bench": "gpu_suite", "quick": "--quick" in sys.argv, "budget_s": budget,
           "machine": {"host": platform.node(), "cpu": platform.processor() or platform.machine(), "cores": os.cpu_count()}}
    gl = _child(["--gl-info"], deadline)
    gl.pop("seconds", None)
    doc.update(gl)
    sections = {}
    for name in only:
        t = time.perf_counter()
        if name == "streamlines":
            r = section_streamlines(c, arg("keep", ""), deadline) if deadline - time.monotonic() >= 5 else {"skipped": "the suite's time budget was spent"}
            r["seconds"] = time.perf_counter() - t
        else:
            r = _child(["--section", name], deadline)
        sections[name] = r
    doc["sections"] = sections
    doc["total_s"] = time.monotonic() - t0
    print(json.dumps(doc, indent=1), flush=True)


if __name__ == "__main__":
    if "--gl-info" in sys.argv:
        print(json.dumps(_gl()), flush=True)
    else:
        main()
