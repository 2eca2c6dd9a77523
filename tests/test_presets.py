"""Every preset validates and renders with zero extra arguments (at a small size here;
full-size renders belong to the gallery script and the benchmarks)."""
from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

import inkgraph
from inkgraph.resources import presets_root

PRESETS = sorted(p.name for p in presets_root().glob("*.json"))
REQUIRED = {
    "hatched_brain.json", "fig01_in_situ.json", "fig06_ssao_hatching.json", "fig07_stipple_gray_matter.json",
    "fig10_halo_see_through.json", "fig11a_screen.json", "fig11b_print.json", "fig12_brain_skull.json",
    "fig13_anaglyph.json", "fig14_tumour.json",
}


def test_all_issue_presets_exist():
    assert REQUIRED <= set(PRESETS)


@pytest.mark.parametrize("name", PRESETS)
def test_preset_renders(name, gl):
    g = inkgraph.load(presets_root() / name)
    assert g.validate() == []
    img = np.asarray(g.render(size=(160, 150), ssaa=1))
    assert img.shape == (150, 160, 4)
    assert (img[..., :3] < 128).any(), "no ink"
    assert (img[0, :, :3] == 255).all(), "the frame's top row should be paper"


def test_print_preset_is_pure_black_and_white(gl):
    g = inkgraph.load(presets_root() / "fig11b_print.json")
    img = np.asarray(g.render(size=(200, 200)))
    assert set(np.unique(img[..., :3])) <= {0, 255}


def test_anaglyph_preset_has_red_and_cyan_eyes(gl):
    g = inkgraph.load(presets_root() / "fig13_anaglyph.json")
    img = np.asarray(g.render(size=(160, 150), ssaa=1))
    assert not np.array_equal(img[..., 0], img[..., 1])
    assert np.array_equal(img[..., 1], img[..., 2])


def test_default_preset_from_the_command_line_with_zero_arguments(tmp_path):
    out = tmp_path / "fig.png"
    p = subprocess.run([sys.executable, "-m", "inkgraph.cli", "render", str(presets_root() / "fig07_stipple_gray_matter.json"), "-o", str(out)],
                       capture_output=True, text=True, cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    assert Image.open(out).size == tuple(json.loads((presets_root() / "fig07_stipple_gray_matter.json").read_text())["settings"]["size"])
