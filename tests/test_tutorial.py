"""The tutorial's commands, run in order on data made from the bundled dataset."""
from __future__ import annotations

import re
import shlex
import subprocess
import sys
from pathlib import Path

import numpy as np
from PIL import Image

from inkgraph.resources import presets_root

ROOT = Path(__file__).resolve().parent.parent
TUTORIAL = ROOT / "docs" / "tutorial.md"


def _commands() -> list[list[str]]:
    blocks = re.findall(r"```sh\n(.*?)```", TUTORIAL.read_text(), flags=re.S)
    return [shlex.split(line) for block in blocks for line in block.strip().splitlines() if line.strip()]


def test_tutorial_commands_produce_its_figures(tmp_path):
    (tmp_path / "graphs").symlink_to(presets_root())
    (tmp_path / "scripts").symlink_to(ROOT / "scripts")
    commands = _commands()
    assert [c[0] for c in commands] == ["python"] + ["inkgraph"] * 9
    for cmd in commands:
        argv = [sys.executable] + cmd[1:] if cmd[0] == "python" else [sys.executable, "-m", "inkgraph.cli"] + cmd[1:]
        p = subprocess.run(argv, capture_output=True, text=True, cwd=tmp_path)
        assert p.returncode == 0, f"{shlex.join(cmd)}\n{p.stderr}"
    for name, size in (("my_in_situ.png", (935, 888)), ("my_view.png", (935, 888))):
        img = np.asarray(Image.open(tmp_path / name).convert("L"))
        assert img.shape == size[::-1] and (img < 128).mean() > 0.02
    # the figure the tutorial shows: the gallery's fig01, rendered from the bundled data
    shown = np.asarray(Image.open(ROOT / "docs" / "gallery" / "fig01_in_situ.png").convert("L"))
    mine = np.asarray(Image.open(tmp_path / "my_in_situ.png").convert("L"))
    assert (np.abs(shown.astype(int) - mine.astype(int)) <= 8).mean() > 0.98
    gray = np.asarray(Image.open(tmp_path / "my_view.png").convert("L"))
    assert ((gray > 40) & (gray < 215)).mean() > 0.005          # screen style: gray context marks
    # "Your own surfaces": the FreeSurfer and VTK copies of the bundled GIFTI surface draw
    # the very same figure (the FreeSurfer file's tkr-RAS vertices placed by its c_ras)
    p = subprocess.run([sys.executable, "-m", "inkgraph.cli", "render", "graphs/surface_context.json", "-o", "gifti.png",
                        "--size", "300x285", "--ssaa", "1"], capture_output=True, text=True, cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    gifti = np.asarray(Image.open(tmp_path / "gifti.png").convert("L"))
    assert (gifti < 128).mean() > 0.02
    for name in ("my_pial.png", "my_vtk.png"):
        assert np.array_equal(np.asarray(Image.open(tmp_path / name).convert("L")), gifti), name
    cortex = np.asarray(Image.open(tmp_path / "my_cortex.png").convert("L"))
    assert (cortex < 128).mean() > 0.02 and not np.array_equal(cortex, gifti)
    tif = Image.open(tmp_path / "my_print.tif")
    assert tif.size == (2400, 2400) and tif.mode == "1" and tif.info["compression"] == "group4"
    assert round(tif.info["dpi"][0]) == 600
