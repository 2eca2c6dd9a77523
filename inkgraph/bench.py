"""``inkgraph bench``: cold start, camera orbit and parameter-change timings, per node.

All numbers come from one process on one machine; compare them as ratios within a
run.  Frame times include reading the figure back (which waits for the GPU).
"""
from __future__ import annotations

import dataclasses
import platform
import resource
import statistics
import time

from .errors import ParamError
from .executor import Executor, FrameRequest
from .graph import Graph
from .gpu.runtime import get_runtime
from . import readers

__all__ = ["run_bench", "format_report", "pick_param"]


def pick_param(graph: Graph, ex: Executor) -> str | None:
    """A numeric parameter of a view-dependent node to vary: HatchLayer's spacing if present."""
    best = None
    for nid in graph.topological_order():
        cls = type(ex.node(nid))
        if not cls.view_dependent:
            continue
        for name, f in cls.Params.model_fields.items():
            if f.annotation in (float,):
                cand = f"{nid}.{name}"
                if cls.type_name == "HatchLayer" and name == "spacing":
                    return cand
                best = best or cand
    return best


def _stats(times: list[float]) -> dict:
    return {
        "frames": len(times),
        "median_s": statistics.median(times),
        "mean_s": statistics.fmean(times),
        "min_s": min(times),
        "fps": 1.0 / statistics.median(times),
    }


def _node_table(ex: Executor) -> dict:
    out = {}
    for nid, s in ex.stats.items():
        if s.runs:
            out[nid] = {
                "type": type(ex.node(nid)).type_name,
                "runs": s.runs,
                "cpu_ms_per_run": 1000 * s.cpu_time / s.runs,
                "gpu_ms_per_run": 1000 * s.gpu_time / s.runs,
            }
    return out


def run_bench(graph: Graph, request: FrameRequest, frames: int = 20, param: str | None = None) -> dict:
    """Measure a graph.

    Returns
    -------
    dict
        ``cold``, ``orbit`` and ``param_change`` timings, each with per-node CPU and GPU
        (timer query) milliseconds, plus the GL renderer and peak resident memory.
    """
    if frames < 1:
        raise ParamError(f"--frames {frames}: must be at least 1")
    readers._CACHE.clear()
    rt = get_runtime()
    rt.reset_caches()
    try:
        t0 = time.perf_counter()
        ex = Executor(graph, runtime=rt, profile=True)
        ex.render_array(request)
        cold = time.perf_counter() - t0
        cold_nodes = _node_table(ex)

        # orbit: unprofiled frame times, then a profiled pass for the per-node split
        def orbit(profile: bool) -> list[float]:
            ex.profile = profile
            times = []
            for i in range(frames):
                view = request.view.model_copy(update={"azimuth": request.view.azimuth + 360.0 * (i + 1) / frames})
                req = dataclasses.replace(request, view=view)
                t = time.perf_counter()
                ex.render_array(req)
                times.append(time.perf_counter() - t)
            return times

        orbit_times = orbit(False)
        ex.reset_stats()
        orbit(True)
        orbit_nodes = _node_table(ex)

        target = param or pick_param(graph, ex)
        param_report = None
        if target is not None:
            nid, key = target.split(".", 1)
            if nid not in graph.nodes:
                raise ParamError(f"--param {target!r}: no node {nid!r}")
            cls = type(ex.node(nid))
            if key not in cls.Params.model_fields:
                raise ParamError(f"--param {target!r}: node {nid!r} has no parameter {key!r}")
            base = getattr(ex.node(nid).params, key)
            if not isinstance(base, (int, float)) or isinstance(base, bool):
                raise ParamError(f"--param {target!r}: {base!r} is not numeric")
            g = graph.copy()

            def change(profile: bool) -> list[float]:
                ex.profile = profile
                times = []
                for i in range(frames):
                    g.nodes[nid].params[key] = base * (1.0 + 0.05 * ((i % 2) * 2 - 1) * (1 + i % 3))
                    t = time.perf_counter()
                    ex.update(g)
                    ex.render_array(request)
                    times.append(time.perf_counter() - t)
                return times

            change_times = change(False)
            ex.reset_stats()
            change(True)
            param_report = {"param": target, **_stats(change_times), "nodes": _node_table(ex)}
        ex.release()
    finally:
        renderer = rt.renderer
    return {
        "graph": graph.title or "",
        "size": list(request.size),
        "ssaa": request.ssaa,
        "preview": request.preview,
        "gl_renderer": renderer,
        "machine": f"{platform.node()} {platform.machine()} {platform.processor() or ''}".strip(),
        "cold": {"seconds": cold, "nodes": cold_nodes},
        "orbit": {**_stats(orbit_times), "nodes": orbit_nodes},
        "param_change": param_report,
        "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0,
    }


def format_report(r: dict) -> str:
    lines = [
        f"graph {r['graph']!r} at {r['size'][0]}x{r['size'][1]} (ssaa {r['ssaa']}{', preview frames' if r.get('preview') else ''}) on {r['gl_renderer']}",
        f"cold render: {r['cold']['seconds']:.3f} s",
        f"orbit: {r['orbit']['fps']:.2f} fps (median {1000 * r['orbit']['median_s']:.1f} ms over {r['orbit']['frames']} frames)",
    ]
    if r["param_change"]:
        pc = r["param_change"]
        lines.append(f"parameter change ({pc['param']}): {pc['fps']:.2f} fps (median {1000 * pc['median_s']:.1f} ms)")
    lines.append(f"peak memory: {r['peak_rss_mb']:.0f} MB")
    for phase in ("cold", "orbit", "param_change"):
        block = r[phase]
        if not block:
            continue
        lines.append(f"{phase} per node (ms per run: cpu / gpu):")
        for nid, n in block["nodes"].items():
            lines.append(f"  {nid:<16} {n['type']:<18} {n['runs']:>4} runs  {n['cpu_ms_per_run']:8.2f} / {n['gpu_ms_per_run']:8.2f}")
    return "\n".join(lines)
