"""The checkout is the package: it imports from the repository's root without any
install, the README's Python example runs as written, and a notebook shows a graph."""
from __future__ import annotations

import ast
import io
import json
import os
import re
import site
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

import inkgraph
from inkgraph._source_tree import SUBPACKAGES

from conftest import ball_graph

REPO = Path(__file__).resolve().parent.parent


def bare_python(code: str, cwd: Path) -> subprocess.CompletedProcess:
    """Run ``code`` with ``python -S`` in ``cwd``: no site processing, so no ``.pth``
    file runs and the editable install's finder is not there; the dependencies'
    site-packages folders go on ``sys.path`` *after* the working directory, as plain
    folders.  ``import inkgraph`` then finds only what is in ``cwd``."""
    deps = [p for p in site.getsitepackages() + [site.getusersitepackages()] if os.path.isdir(p)]
    prelude = f"import sys\nsys.path.extend({deps!r})\n"
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME", "PYTHONSTARTUP")}
    return subprocess.run([sys.executable, "-S", "-c", prelude + code], cwd=cwd, env=env, capture_output=True, text=True, timeout=300)


def test_the_subpackages_map_as_pyproject_installs_them():
    tomllib = pytest.importorskip("tomllib")
    cfg = tomllib.loads((REPO / "pyproject.toml").read_text())["tool"]["setuptools"]
    mapped = {name: folder for name, folder in cfg["package-dir"].items() if name != "inkgraph"}
    assert mapped == SUBPACKAGES


def test_the_checkout_imports_and_renders_without_an_install(write_graph):
    graph = write_graph(ball_graph())
    code = f"""
import json
import inkgraph, inkgraph.nodes, inkgraph.shaders
from inkgraph.resources import data_root, presets_root, shader_root
img = inkgraph.load({str(graph)!r}).render(size=(48, 40))
print(json.dumps({{
    "files": [inkgraph.__file__, inkgraph.nodes.__file__, inkgraph.shaders.__file__],
    "roots": [str(shader_root()), str(data_root()), str(presets_root())],
    "editable": sorted(m for m in sys.modules if "editable" in m),
    "shape": list(img.shape), "ink": float((img[..., 0] < 128).mean()),
}}))
"""
    p = bare_python(code, REPO)
    assert p.returncode == 0, p.stderr
    r = json.loads(p.stdout.splitlines()[-1])
    assert r["editable"] == []  # really the source tree, not the editable install
    assert r["files"] == [str(REPO / "inkgraph/__init__.py"), str(REPO / "nodes/__init__.py"), str(REPO / "shaders/__init__.py")]
    assert r["roots"] == [str(REPO / "shaders"), str(REPO / "data"), str(REPO / "graphs")]
    assert r["shape"] == [40, 48, 4] and r["ink"] > 0.02


def readme_python() -> str:
    """The README's Python example, exactly as written there."""
    text = (REPO / "README.md").read_text()
    after = text[text.index("From Python"):]
    return re.search(r"```python\n(.*?)```", after, flags=re.S).group(1)


@pytest.mark.parametrize("where", ["checkout", "elsewhere"])
def test_the_readme_example_re_runs_the_hatching_only(where, tmp_path):
    """Run literally from the repository's root without an install, and from another
    folder with the installed package; it prints what its last comment says."""
    code = readme_python()
    if where == "checkout":
        p = bare_python(code, REPO)
    else:
        env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
        p = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, env=env, capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr
    counts = ast.literal_eval(p.stdout.splitlines()[-1])
    promised = ast.literal_eval(code.rstrip().splitlines()[-1].split("#", 1)[1].strip())
    assert counts == promised
    # what the comment claims: the second frame ran the hatching and what reads it, nothing else
    assert counts["hatch"] == 2 and counts["composite"] == 2
    assert all(n == 1 for k, n in counts.items() if k not in ("hatch", "composite"))


def test_a_notebook_shows_the_graph_as_its_figure(write_graph, gl):
    doc = ball_graph()
    doc["settings"]["size"] = [960, 768]
    g = inkgraph.load(write_graph(doc))
    png = g._repr_png_()
    im = Image.open(io.BytesIO(png))
    assert im.size == (480, 384)  # the longer side 480, in the graph's proportions
    shown = np.asarray(im)
    # the figure, not a crop: the ball is in the middle with paper all round
    ink = shown[..., 0] < 128
    assert 0.02 < ink.mean() < 0.5 and not ink[:10].any() and not ink[-10:].any()
    # the same picture as rendering that size at the dpi scaled alike
    np.testing.assert_array_equal(shown, np.asarray(g.render(size=(480, 384), dpi=48.0)))
    assert inkgraph.Graph()._repr_png_() is None  # nothing to show: Jupyter prints the repr


def test_pip_install_takes_every_package_and_data_file():
    """Each package folder is in pyproject's `packages`, and each file of the
    installed data folders matches its package-data (so a wheel is the checkout)."""
    import fnmatch

    tomllib = pytest.importorskip("tomllib")
    cfg = tomllib.loads((REPO / "pyproject.toml").read_text())["tool"]["setuptools"]
    folders = {name: REPO / folder for name, folder in cfg["package-dir"].items()}
    found = set()
    for name, folder in folders.items():
        for init in folder.rglob("__init__.py"):
            rel = init.parent.relative_to(folder)
            sub = ".".join((name, *rel.parts))
            if sub not in folders or folders[sub] == init.parent:
                found.add(sub)
    assert found == set(cfg["packages"])
    missing = []
    for name, patterns in cfg["package-data"].items():
        folder = folders[name]
        for f in folder.rglob("*"):
            if f.is_dir() or "__pycache__" in f.parts or f.suffix in (".py", ".pyc"):
                continue
            rel = f.relative_to(folder).as_posix()
            if not any(fnmatch.fnmatchcase(rel, p) and rel.count("/") == p.count("/") for p in patterns):
                missing.append(f"{name}: {rel}")
    assert missing == []
