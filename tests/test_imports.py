"""The package's layers: no import cycles, and everything but rendering works without OpenGL."""
from __future__ import annotations

import ast
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import networkx as nx

from conftest import ball_graph

REPO = Path(__file__).resolve().parent.parent
# package name -> folder (pyproject.toml installs nodes/ as inkgraph.nodes)
PACKAGES = {"inkgraph": REPO / "inkgraph", "inkgraph.nodes": REPO / "nodes"}


def _modules() -> dict[str, Path]:
    mods = {}
    for pkg, root in PACKAGES.items():
        for path in root.rglob("*.py"):
            if "build" in path.relative_to(root).parts:
                continue
            parts = list(path.relative_to(root).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts = parts[:-1]
            mods[".".join([pkg, *parts])] = path
    return mods


def _is_type_checking(test: ast.expr) -> bool:
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING"
    )


def _imports(tree: ast.AST):
    """Every import statement, function-local ones included; the bodies of
    ``if TYPE_CHECKING:`` never run, so they are left out.  Literal
    ``importlib.import_module("...")`` calls count as imports too."""
    stack = [tree]
    while stack:
        node = stack.pop()
        if isinstance(node, ast.If) and _is_type_checking(node.test):
            stack.extend(node.orelse)
            continue
        if isinstance(node, (ast.Import, ast.ImportFrom)):
            yield node
        elif (isinstance(node, ast.Call) and getattr(node.func, "attr", getattr(node.func, "id", "")) == "import_module"
              and node.args and isinstance(node.args[0], ast.Constant) and isinstance(node.args[0].value, str)
              and not node.args[0].value.startswith(".")):
            yield ast.Import(names=[ast.alias(name=node.args[0].value)])
        stack.extend(ast.iter_child_nodes(node))


def import_graph() -> nx.DiGraph:
    mods = _modules()
    g = nx.DiGraph()
    for name, path in mods.items():
        g.add_node(name)
        is_pkg = path.name == "__init__.py"
        for imp in _imports(ast.parse(path.read_text(), str(path))):
            targets = []
            if isinstance(imp, ast.Import):
                targets = [a.name for a in imp.names]
            else:
                if imp.level:
                    base = name.split(".") if is_pkg else name.split(".")[:-1]
                    base = base[: len(base) - (imp.level - 1)]
                    mod = ".".join(base + ([imp.module] if imp.module else []))
                else:
                    mod = imp.module
                # "from PKG import name": the submodule PKG.name when there is one, else PKG
                targets = [f"{mod}.{a.name}" if f"{mod}.{a.name}" in mods else mod for a in imp.names]
            for t in targets:
                # the deepest module of the package that the name lies in
                while t and t not in mods:
                    t = t.rpartition(".")[0]
                if t and t != name:
                    g.add_edge(name, t)
    return g


def test_the_import_graph_is_read_correctly():
    g = import_graph()
    # a function-local import counts (Graph.render), and so do relative ones
    assert g.has_edge("inkgraph.graph", "inkgraph.executor")
    assert g.has_edge("inkgraph.executor", "inkgraph.planner")
    assert g.has_edge("inkgraph.registry", "inkgraph.nodes")
    # TYPE_CHECKING imports never run
    assert not g.has_edge("inkgraph.planner", "inkgraph.graph")
    # "from . import planes" reads the submodule, not the package's __init__
    assert g.has_edge("inkgraph.editor.panels", "inkgraph.editor.planes")
    assert not g.has_edge("inkgraph.editor.panels", "inkgraph.editor")


def test_the_package_has_no_import_cycles():
    g = import_graph()
    tangles = [sorted(c) for c in nx.strongly_connected_components(g) if len(c) > 1]
    # name one cycle per tangle of modules that import each other
    found = [" -> ".join(nx.find_cycle(g.subgraph(c))[i][0] for i in range(len(nx.find_cycle(g.subgraph(c))))) for c in tangles]
    assert tangles == [], "import cycles: " + "; ".join(found)


_BLOCK_GL = """
import sys
class _NoGL:
    def find_spec(self, name, path=None, target=None):
        if name == "moderngl" or name.startswith("moderngl.") or name == "glcontext" or name.startswith("glcontext."):
            raise ImportError(f"{name} blocked by the test")
        return None
sys.meta_path.insert(0, _NoGL())
"""


def _run_without_gl(tmp_path: Path, code: str) -> subprocess.CompletedProcess:
    site = tmp_path / "site"
    site.mkdir(exist_ok=True)
    (site / "sitecustomize.py").write_text(_BLOCK_GL)
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(site), *filter(None, [os.environ.get("PYTHONPATH")])]))
    return subprocess.run([sys.executable, "-c", textwrap.dedent(code)], capture_output=True, text=True, cwd=tmp_path, env=env,
                          timeout=120)


def test_loading_validating_and_listing_need_no_opengl(write_graph, tmp_path):
    graph = write_graph(ball_graph())
    bad = write_graph({**ball_graph(), "links": ball_graph()["links"][:-1] + [{"from": "hatch.ink", "to": "out.image"}]}, "bad.json")
    p = _run_without_gl(tmp_path, f"""
        import sys, io, contextlib, json
        try:
            import moderngl
        except ImportError as e:
            print("blocked:", e)
        import inkgraph
        from inkgraph.cli import main
        from inkgraph.planner import FrameRequest, Planner
        g = inkgraph.load({str(graph)!r})
        assert g.validate() == [], g.validate()
        plan = Planner(g).plan(FrameRequest.make(g))
        print("order:", " ".join(plan.order))
        for argv in (["validate", {str(graph)!r}], ["validate", {str(bad)!r}], ["nodes"], ["nodes", "--json"], ["schema"], ["presets"]):
            out, err = io.StringIO(), io.StringIO()
            with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
                code = main(argv)
            print(argv[0], code, len(out.getvalue()), err.getvalue().strip().splitlines()[:1])
        print("gl modules:", sorted(m for m in sys.modules if m.startswith(("moderngl", "glcontext")) and sys.modules[m] is not None))
        print("executor imported:", "inkgraph.executor" in sys.modules)
    """)
    assert p.returncode == 0, p.stderr
    lines = p.stdout.splitlines()
    assert lines[0] == "blocked: moderngl blocked by the test"
    assert lines[1] == "order: vol iso gb ao hatch out"
    status = {}
    for line in lines[2:8]:
        verb, code, rest = line.split(" ", 2)
        status.setdefault(verb, []).append((int(code), rest))
    assert status["validate"][0][0] == 0
    assert status["validate"][1][0] == 2 and "no input 'image'" in status["validate"][1][1]
    assert all(code == 0 and int(rest.split(" ")[0]) > 100 for code, rest in status["nodes"] + status["schema"] + status["presets"])
    assert lines[8:] == ["gl modules: []", "executor imported: False"]
