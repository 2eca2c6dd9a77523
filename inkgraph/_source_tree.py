"""A checkout of the repository imports as the package that ``pip install`` makes.

``pyproject.toml`` installs the folders ``nodes/``, ``shaders/``, ``graphs/`` and
``data/`` of the repository *under* the package (``inkgraph.nodes`` ...).  When
Python imports ``inkgraph`` straight from a checkout (started in the repository's
root, a notebook beside it, ``PYTHONPATH`` naming it), those folders lie beside
``inkgraph/`` instead of inside it, and ``import inkgraph.shaders`` would fail.
`install` then puts a finder on ``sys.meta_path`` that answers for exactly those
four names, with the checkout's folders, so the source tree is the installed
package without links or a set-up script.

Links (``inkgraph/nodes -> ../nodes``) would do the same on Linux, but they come
out of git as small text files where links are off (Windows), they give every
module two paths (tracebacks and coverage name ``inkgraph/nodes/hatch.py`` next to
``nodes/hatch.py``), and tools walking ``inkgraph/`` see every node twice.  An
installed inkgraph has the folders inside its own and never installs the finder.
"""
from __future__ import annotations

import sys
from importlib.util import spec_from_file_location
from pathlib import Path

__all__ = ["SUBPACKAGES", "install"]

# package name -> folder at the repository root (pyproject.toml's package-dir;
# tests/test_packaging.py checks that the two agree)
SUBPACKAGES = {
    "inkgraph.nodes": "nodes",
    "inkgraph.shaders": "shaders",
    "inkgraph.graphs": "graphs",
    "inkgraph.data": "data",
}

_PACKAGE_DIR = Path(__file__).resolve().parent


class _SourceTreeFinder:
    """Finds ``inkgraph.nodes`` & co. in the folders beside this checkout's ``inkgraph/``."""

    def __init__(self, root: Path):
        self.root = root

    def find_spec(self, fullname: str, path=None, target=None):
        folder = SUBPACKAGES.get(fullname)
        if folder is None:
            return None
        parent = sys.modules.get("inkgraph")
        if parent is None or Path(getattr(parent, "__file__", "") or "").resolve().parent != _PACKAGE_DIR:
            return None  # another inkgraph was imported since: not ours to answer for
        init = self.root / folder / "__init__.py"
        if not init.is_file():
            return None
        return spec_from_file_location(fullname, init, submodule_search_locations=[str(init.parent)])

    def __repr__(self) -> str:
        return f"<inkgraph source tree finder for {self.root}>"


def install() -> None:
    """Map the subpackages onto the checkout's folders when imported from a checkout.

    A checkout is recognised by ``pyproject.toml`` beside ``inkgraph/`` and the
    subpackages' folders there, with none of them inside ``inkgraph/`` (an
    installed package has them inside).  Put first on ``sys.meta_path``, so that an
    editable install of *another* checkout cannot lend this one its nodes.
    """
    root = _PACKAGE_DIR.parent
    if not (root / "pyproject.toml").is_file():
        return
    if any((_PACKAGE_DIR / name.rpartition(".")[2]).exists() for name in SUBPACKAGES):
        return
    if not all((root / folder / "__init__.py").is_file() for folder in SUBPACKAGES.values()):
        return
    if any(type(f).__name__ == "_SourceTreeFinder" and getattr(f, "root", None) == root for f in sys.meta_path):
        return
    sys.meta_path.insert(0, _SourceTreeFinder(root))
