"""The same graph, view and size give the same pixels in every run and every process."""
from __future__ import annotations

import subprocess
import sys

import numpy as np
from PIL import Image

from inkgraph.resources import presets_root


def test_two_processes_render_identical_pixels(tmp_path):
    outs = []
    for i in range(2):
        out = tmp_path / f"run{i}.png"
        p = subprocess.run([sys.executable, "-m", "inkgraph.cli", "render", str(presets_root() / "fig07_stipple_gray_matter.json"),
                            "-o", str(out), "--size", "200x180"], capture_output=True, text=True, cwd=tmp_path)
        assert p.returncode == 0, p.stderr
        outs.append(np.asarray(Image.open(out)))
    assert np.array_equal(outs[0], outs[1])
    assert (outs[0] < 128).any()
