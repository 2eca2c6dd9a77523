"""Shared bits of the benchmark scripts: JSON-line output and a machine description."""
from __future__ import annotations

import json
import os
import platform
import statistics
import sys
import time


def machine() -> dict:
    from inkgraph.gpu import get_runtime

    return {
        "host": platform.node(),
        "cpu": platform.processor() or platform.machine(),
        "cores": os.cpu_count(),
        "gl_renderer": get_runtime().renderer,
    }


def emit(**record) -> None:
    """Print one measurement as a JSON line."""
    print(json.dumps(record), flush=True)


def timed(fn, repeat: int, warmup: int = 1) -> dict:
    """Median and min wall time of ``fn()`` over ``repeat`` runs after ``warmup``."""
    for _ in range(warmup):
        fn()
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return {"median_s": statistics.median(times), "min_s": min(times), "runs": repeat}


def arg(name: str, default):
    """``--name value`` from the command line, else ``default``."""
    if f"--{name}" in sys.argv:
        return type(default)(sys.argv[sys.argv.index(f"--{name}") + 1])
    return default
