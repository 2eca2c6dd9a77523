"""The tutorial's commands, run in order on data made from the bundled dataset.

The figure the tutorial renders is compared with the one it shows,
``docs/gallery/fig01_in_situ.png`` (a golden image: at most 2 % of the pixels may
differ by more than 8 gray levels).  On failure the test writes the rendering and a
diff image (red: pixels beyond the tolerance, over the reference faded) and names
them.  After a change that is meant to alter the figure, regenerate the reference with

    INKGRAPH_REGEN_GOLDEN=1 pytest tests/test_tutorial.py

(docs/gallery.md says the same).
"""
from __future__ import annotations

import os
import re
import shlex
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from inkgraph.resources import presets_root

ROOT = Path(__file__).resolve().parent.parent
TUTORIAL = ROOT / "docs" / "tutorial.md"


GOLDEN = ROOT / "docs" / "gallery" / "fig01_in_situ.png"
TOLERANCE = 8          # gray levels a pixel may differ by
MAX_DIFFERING = 0.02   # fraction of pixels allowed beyond it


def diff_image(reference: np.ndarray, actual: np.ndarray) -> np.ndarray:
    """An RGB picture of where two gray images differ: the reference faded to light
    gray, pixels beyond `TOLERANCE` in red.

    Parameters
    ----------
    reference, actual : (H, W) uint8 ndarray
    """
    bad = np.abs(reference.astype(int) - actual.astype(int)) > TOLERANCE
    faded = (192 + reference.astype(np.uint16) // 4).astype(np.uint8)
    out = np.repeat(faded[..., None], 3, axis=2)
    out[bad] = (255, 0, 0)
    return out


def compare_golden(rendered: Path, golden: Path, out_dir: Path) -> None:
    """Assert ``rendered`` matches ``golden`` within the tolerance; on failure write
    ``*_actual.png`` and ``*_diff.png`` into ``out_dir`` and name them.  With
    ``INKGRAPH_REGEN_GOLDEN=1`` the rendering becomes the new reference instead."""
    if os.environ.get("INKGRAPH_REGEN_GOLDEN") == "1":
        golden.write_bytes(rendered.read_bytes())
        return
    ref = np.asarray(Image.open(golden).convert("L"))
    got = np.asarray(Image.open(rendered).convert("L"))
    assert got.shape == ref.shape, f"{rendered.name} is {got.shape[::-1]}, the reference {golden.name} {ref.shape[::-1]}"
    differing = float((np.abs(ref.astype(int) - got.astype(int)) > TOLERANCE).mean())
    if differing > MAX_DIFFERING:
        stem = golden.stem
        Image.fromarray(got).save(out_dir / f"{stem}_actual.png")
        Image.fromarray(diff_image(ref, got)).save(out_dir / f"{stem}_diff.png")
        raise AssertionError(
            f"{differing:.1%} of the pixels differ from {golden} by more than {TOLERANCE} gray levels "
            f"(allowed {MAX_DIFFERING:.0%}); see {out_dir / (stem + '_diff.png')} and {out_dir / (stem + '_actual.png')}. "
            "If the change is meant, regenerate: INKGRAPH_REGEN_GOLDEN=1 pytest tests/test_tutorial.py"
        )


def test_a_golden_mismatch_writes_the_diff_image_and_names_it(tmp_path):
    ref = np.full((40, 50), 255, np.uint8)
    ref[10:20, 10:20] = 0
    golden, rendered = tmp_path / "ref.png", tmp_path / "out.png"
    Image.fromarray(ref).save(golden)
    moved = np.roll(ref, 5, axis=1)                 # 100 of 2000 pixels change: 5 %
    Image.fromarray(moved).save(rendered)
    with pytest.raises(AssertionError, match=r"5\.0% of the pixels differ .* see .*ref_diff\.png"):
        compare_golden(rendered, golden, tmp_path)
    diff = np.asarray(Image.open(tmp_path / "ref_diff.png"))
    red = (diff == (255, 0, 0)).all(-1)
    assert red.sum() == 100 and red[10:20, 10:15].all() and red[10:20, 20:25].all()
    assert np.array_equal(np.asarray(Image.open(tmp_path / "ref_actual.png")), moved)
    compare_golden(golden, golden, tmp_path)         # identical: passes, writes nothing new


def test_regenerating_replaces_the_reference(tmp_path, monkeypatch):
    golden, rendered = tmp_path / "ref.png", tmp_path / "out.png"
    Image.fromarray(np.zeros((8, 8), np.uint8)).save(golden)
    Image.fromarray(np.full((8, 8), 255, np.uint8)).save(rendered)
    monkeypatch.setenv("INKGRAPH_REGEN_GOLDEN", "1")
    compare_golden(rendered, golden, tmp_path)
    assert golden.read_bytes() == rendered.read_bytes()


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
    compare_golden(tmp_path / "my_in_situ.png", GOLDEN, tmp_path)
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
