"""GPU exhaustion and interrupted writes: a clear error, and never a half-written file."""
from __future__ import annotations

import json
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


_WRITER = """
import sys, numpy as np
from inkgraph.imageio import write_image
rng = np.random.default_rng(int(sys.argv[2]))
img = rng.integers(0, 255, (3000, 3000, 3), dtype=np.uint8)   # incompressible: a slow write
while True:
    write_image(sys.argv[1], img)
"""


@pytest.mark.parametrize("delay", [0.3, 0.8, 1.5])
def test_a_write_killed_at_any_moment_leaves_the_old_or_the_new_file(tmp_path, delay):
    target = tmp_path / "figure.png"
    Image.fromarray(np.zeros((10, 10, 3), np.uint8)).save(target)
    p = subprocess.Popen([sys.executable, "-c", _WRITER, str(target), "1"], cwd=tmp_path)
    time.sleep(delay)
    p.send_signal(signal.SIGKILL)
    p.wait()
    with Image.open(target) as im:
        im.load()                                  # a complete image, never a truncated one
        assert im.size in ((10, 10), (3000, 3000))


def test_a_graph_save_killed_midway_leaves_a_valid_graph(tmp_path):
    target = tmp_path / "g.json"
    doc = ball_graph()
    target.write_text(json.dumps(doc))
    code = (
        "import sys, inkgraph\n"
        "g = inkgraph.load(sys.argv[1])\n"
        "for i in range(400):\n"
        "    g.add_node(f'n{i}', 'GBuffer', {}, pos=[i, i])\n"
        "while True:\n"
        "    inkgraph.save(g, sys.argv[1])\n"
    )
    p = subprocess.Popen([sys.executable, "-c", code, str(target)], cwd=tmp_path)
    time.sleep(1.5)
    p.send_signal(signal.SIGKILL)
    p.wait()
    g = inkgraph.load(target)                      # parses: old or complete new
    assert len(g.nodes) in (6, 406)
