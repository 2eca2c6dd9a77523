"""GPU exhaustion and interrupted writes: a clear error, and never a half-written file."""
from __future__ import annotations

import json
import select
import signal
import subprocess
import sys
import time
from pathlib import Path

import moderngl
import numpy as np
import pytest
from PIL import Image

import inkgraph
from inkgraph import Executor, FrameRequest, GPUError
from inkgraph.cli import main
from inkgraph.resources import presets_root

from conftest import ball_graph


def test_gl_out_of_memory_mid_render_is_a_clear_error(write_graph, gl, monkeypatch, capsys, tmp_path):
    g = write_graph(ball_graph())
    real = gl.pool.acquire

    def refuse(size, components=4, dtype="f1", depth=False):
        if components == 1 and dtype == "f1":      # SSAO's 8-bit target, the first such allocation
            raise moderngl.Error("GL_OUT_OF_MEMORY")
        return real(size, components, dtype, depth)

    monkeypatch.setattr(gl.pool, "acquire", refuse)
    out = tmp_path / "o.png"
    code = main(["render", str(g), "-o", str(out), "--size", "64x48"])
    err = capsys.readouterr().err
    assert code == 2
    assert err == "error: node 'ao' (SSAO): the GPU refused the work (GL_OUT_OF_MEMORY); try a smaller --size or --max-tile\n", err
    assert "Traceback" not in err and not out.exists()


def _kill_during_second(cmd: list[str], cwd: Path, fraction: float) -> list[str]:
    """Run a child that announces ``start N`` / ``done N SECONDS`` around each write;
    after its first complete write, SIGKILL it ``fraction`` of that write's duration
    into the second.  Returns the lines it printed; fails unless the kill landed inside
    the second write (started, not reported done: the file then holds the first write,
    or the second when the kill came between its rename and its report)."""
    p = subprocess.Popen(cmd, cwd=cwd, stdout=subprocess.PIPE, text=True, bufsize=1)
    lines: list[str] = []
    try:
        deadline = time.monotonic() + 120
        while not any(l.startswith("start 2") for l in lines):
            ready, _, _ = select.select([p.stdout], [], [], max(0.0, deadline - time.monotonic()))
            line = p.stdout.readline() if ready else ""
            assert line, f"the child stopped or hung before its second write: {lines}"
            lines.append(line.strip())
        first = float(next(l for l in lines if l.startswith("done 1")).split()[2])
        time.sleep(fraction * first)
    finally:
        p.send_signal(signal.SIGKILL)
        rest = p.communicate()[0]
    lines += rest.split()
    assert "done 1" in " ".join(lines) and not any(l.startswith("done 2") for l in lines), lines
    return lines


# two different incompressible images, written in turn: a slow write, and the old and
# the new file can be told apart
_WRITER = """
import sys, time, numpy as np
from inkgraph.imageio import write_image
imgs = [np.random.default_rng(s).integers(0, 255, (2000, 2000, 3), dtype=np.uint8) for s in (1, 2)]
write_image(sys.argv[1] + ".warm.png", imgs[0])   # first use of the encoder: not timed
for k in range(1, 1000):
    print("start", k, flush=True)
    t = time.perf_counter()
    write_image(sys.argv[1], imgs[k % 2])
    print("done", k, time.perf_counter() - t, flush=True)
"""


@pytest.mark.parametrize("fraction", [0.1, 0.4, 0.7])
def test_a_write_killed_midway_leaves_a_complete_file(tmp_path, fraction):
    target = tmp_path / "figure.png"
    Image.fromarray(np.zeros((10, 10, 3), np.uint8)).save(target)
    _kill_during_second([sys.executable, "-c", _WRITER, str(target)], tmp_path, fraction)
    with Image.open(target) as im:
        got = np.asarray(im.convert("RGB"))        # decodes to the end: not truncated
    # the first write (image 1) complete, or the second, if the kill came after its
    # rename: never a mixture or a truncated file
    first, second = (np.random.default_rng(s).integers(0, 255, (2000, 2000, 3), dtype=np.uint8) for s in (2, 1))
    assert np.array_equal(got, first) or np.array_equal(got, second)


def ball_graph_ids() -> list[str]:
    return [n["id"] for n in ball_graph()["nodes"]]


def test_a_graph_save_killed_midway_leaves_a_complete_graph(tmp_path):
    target = tmp_path / "g.json"
    target.write_text(json.dumps(ball_graph()))
    code = (
        "import sys, time, inkgraph\n"
        "g = inkgraph.load(sys.argv[1])\n"
        "for i in range(6000):\n"
        "    g.add_node(f'n{i}', 'GBuffer', {}, pos=[i, i], note='x' * 200)\n"
        "inkgraph.save(g, sys.argv[1] + '.warm.json')\n"   # the first save warms up: not timed
        "for k in range(1, 1000):\n"
        "    g.add_node(f'extra{k}', 'GBuffer', {})\n"
        "    print('start', k, flush=True)\n"
        "    t = time.perf_counter()\n"
        "    inkgraph.save(g, sys.argv[1])\n"
        "    print('done', k, time.perf_counter() - t, flush=True)\n"
    )
    _kill_during_second([sys.executable, "-c", code, str(target)], tmp_path, 0.3)
    g = inkgraph.load(target)                      # parses: the first save or the second, complete
    assert set(g.nodes) - set(ball_graph_ids()) - {f"n{i}" for i in range(6000)} in ({"extra1"}, {"extra1", "extra2"})
