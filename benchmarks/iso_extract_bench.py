"""IsoExtract: compute-shader marching cubes vs scikit-image, on the bundled 1 mm brain.

    python benchmarks/iso_extract_bench.py [--repeat 5] [--threshold 60]

Prints one JSON line per backend and one with the ratio (same run, same machine).
Smoothing and the preview level of detail are off so that only extraction is timed.
"""
from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import arg, emit, machine, timed  # noqa: E402

from inkgraph import testing  # noqa: E402
from inkgraph.nodes import IsoExtract, VolumeSource  # noqa: E402
from inkgraph.resources import data_root  # noqa: E402


def main() -> None:
    repeat = arg("repeat", 5)
    threshold = arg("threshold", 60.0)
    rt = testing.runtime()
    vol = testing.run_node(VolumeSource({"path": str(data_root() / "icbm152_2009a" / "t1.nii.gz")}))["volume"]
    results = {}
    for backend in ("cpu", "gpu"):
        node = IsoExtract({"threshold": threshold, "smooth": 0.0, "backend": backend, "lod_triangles": 0})
        tri = {}

        def once():
            out = testing.run_node(node, volume=vol)["mesh"]
            rt.ctx.finish()
            tri["n"] = out.n_triangles
            testing.release_all()

        results[backend] = timed(once, repeat)
        emit(bench="iso_extract", backend=backend, voxels=list(vol.array.shape), triangles=tri["n"], **results[backend], **machine())
    emit(bench="iso_extract", ratio_gpu_over_cpu=results["gpu"]["median_s"] / results["cpu"]["median_s"], **machine())


if __name__ == "__main__":
    main()
