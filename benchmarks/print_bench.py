"""A print render against a bare G-buffer pass of the same mesh at the same resolution.

    python benchmarks/print_bench.py [GRAPH] [--size 2048x2048] [--ssaa N] [--bare-ssaa 2] [--repeat 3] [--out DIR]

GRAPH defaults to the fig11b_print preset.  Measured in one process, on one GL context:

``print_warm``  the figure at SIZE with SSAA (default: the graph's own), the file written (TIFF, 1-bit Group 4
               for a pure black-and-white image, as ``inkgraph render`` writes it),
               with the view-independent nodes (volumes, iso-surface, tile set) already
               cached: the work a print of a new view costs;
``print_cold``  the same from a fresh executor and empty caches (what one
               ``inkgraph render`` call costs, less Python start-up), once;
``bare``       the graph's GBuffer node alone rasterising the same mesh into a
               (SIZE x BARE_SSAA) G-buffer, then one 8-bit RGBA image of that size read
               back: issue 20's yardstick, 4096x4096 for the 2048x2048 print (the size
               the print's old 2x2 supersampling drew), whatever SSAA the print takes.

Each is the median of REPEAT runs (after one warm-up) unless noted.  Target:
print_warm <= 3 x bare.  One JSON line each, then the ratios, then ``stages``: one
more warm print with the executor profiling (GPU timer per node, the GPU finished
after each) and the output stage timed apart: the resolve, threshold and read-back
(``read_back``), and the file (``write_image``).
"""
from __future__ import annotations

import statistics
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import arg, emit, machine  # noqa: E402

import inkgraph  # noqa: E402
from inkgraph import Executor, FrameRequest  # noqa: E402
from inkgraph.executor import parse_size  # noqa: E402
from inkgraph.imageio import write_image  # noqa: E402
from inkgraph.resources import presets_root  # noqa: E402

TARGET = 3.0


def _median(fn, repeat: int) -> tuple[float, float]:
    fn()  # warm-up
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return statistics.median(times), min(times)


def main() -> None:
    args = [a for i, a in enumerate(sys.argv[1:], 1) if not a.startswith("--") and not sys.argv[i - 1].startswith("--")]
    path = Path(args[0]) if args else presets_root() / "fig11b_print.json"
    graph = inkgraph.load(path)
    graph.check()
    size = parse_size(arg("size", "2048x2048"))
    ssaa = arg("ssaa", graph.settings.ssaa)
    bare_ssaa = arg("bare-ssaa", 2)
    repeat = arg("repeat", 3)
    out_dir = Path(arg("out", "") or tempfile.mkdtemp(prefix="inkgraph_print_"))
    out = out_dir / "print.tif"
    request = FrameRequest.make(graph, size=size, ssaa=ssaa)
    m = machine()

    def render_and_write(ex) -> None:
        image = ex.render_array(request)
        write_image(out, image, dpi=request.dpi)

    t = time.perf_counter()
    cold_ex = Executor(graph)
    render_and_write(cold_ex)
    cold = time.perf_counter() - t
    cold_ex.release()

    ex = Executor(graph)
    gb = next(n for n, s in graph.nodes.items() if s.type == "GBuffer")
    # a new view every run, so every view-dependent node runs again
    views = iter(range(1, 1000))

    def warm() -> None:
        view = graph.view.model_copy(update={"azimuth": graph.view.azimuth + 0.5 * next(views)})
        image = ex.render_array(FrameRequest.make(graph, size=size, ssaa=ssaa, view=view))
        write_image(out, image, dpi=request.dpi)

    warm_med, warm_min = _median(warm, repeat)

    big = (size[0] * bare_ssaa, size[1] * bare_ssaa)
    rgba8 = ex.runtime.ctx.texture(big, 4, dtype="f1")

    def bare() -> None:
        view = graph.view.model_copy(update={"azimuth": graph.view.azimuth + 0.5 * next(views)})
        ex.render(FrameRequest.make(graph, size=big, ssaa=1, view=view), [f"{gb}.gbuffer"])
        ex.runtime.ctx.finish()  # the rasterisation, not just its submission
        rgba8.read()

    bare_med, bare_min = _median(bare, repeat)
    rgba8.release()

    # where a print's time goes: the nodes (GPU timer), the read-back, the file
    from inkgraph.output import read_back

    ex.profile = True
    view = graph.view.model_copy(update={"azimuth": graph.view.azimuth + 0.5 * next(views)})
    req = FrameRequest.make(graph, size=size, ssaa=ssaa, view=view)
    out_name = graph.output
    t = time.perf_counter()
    value = ex.render(req, [out_name])[out_name]
    ex.runtime.ctx.finish()
    t_nodes = time.perf_counter() - t
    image = read_back(ex.runtime, value, out_name, ssaa, req.framebuffer_size, threshold=req.threshold)
    t_read = time.perf_counter() - t - t_nodes
    t = time.perf_counter()
    write_image(out, image, dpi=request.dpi)
    t_write = time.perf_counter() - t
    node_ms = {n: round(1000 * s.last_gpu, 1) for n, s in ex.stats.items() if s.last_gpu}
    ex.profile = False
    ex.release()
    common = dict(graph=path.name, size=list(size), ssaa=ssaa, **m)
    emit(bench="print", what="print_warm", median_s=warm_med, min_s=warm_min, runs=repeat, file=str(out),
         file_bytes=out.stat().st_size, **common)
    emit(bench="print", what="print_cold", seconds=cold, runs=1, **common)
    emit(bench="print", what="bare", gbuffer=list(big), median_s=bare_med, min_s=bare_min, runs=repeat, **common)
    emit(bench="print", ratio=warm_med / bare_med, cold_ratio=cold / bare_med, target=TARGET,
         met=warm_med / bare_med <= TARGET, **common)
    emit(bench="print", what="stages", nodes_s=t_nodes, gpu_ms_per_node=node_ms, read_back_s=t_read, write_s=t_write,
         **common)


if __name__ == "__main__":
    main()
