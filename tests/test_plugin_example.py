"""The example plugin installs, registers through its entry point, renders, and passes its own test."""
from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from conftest import ball_graph

PLUGIN = Path(__file__).resolve().parent.parent / "docs" / "examples" / "inkgraph-outline"


@pytest.fixture(scope="module")
def plugin_path(tmp_path_factory):
    target = tmp_path_factory.mktemp("plugin")
    subprocess.run(
        [sys.executable, "-m", "pip", "install", "-q", "--no-deps", "--no-build-isolation", "--target", str(target), str(PLUGIN)],
        check=True, capture_output=True,
    )
    return target


def _env(plugin_path):
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(plugin_path)] + [p for p in env.get("PYTHONPATH", "").split(os.pathsep) if p])
    return env


def test_plugin_nodes_are_listed_and_render(plugin_path, write_graph, tmp_path):
    env = _env(plugin_path)
    out = subprocess.run([sys.executable, "-m", "inkgraph.cli", "nodes", "--json"], capture_output=True, text=True, env=env, cwd=tmp_path)
    nodes = {n["type"]: n for n in json.loads(out.stdout)}
    assert nodes["Outline"]["origin"] == "outline = inkgraph_outline"
    doc = ball_graph()
    doc["nodes"].append({"id": "outline", "type": "Outline", "params": {"width": 2}})
    doc["links"].append({"from": "gb.gbuffer", "to": "outline.gbuffer"})
    doc["links"].append({"from": "outline.ink", "to": "out.layers"})
    g = write_graph(doc)
    png = tmp_path / "o.png"
    p = subprocess.run([sys.executable, "-m", "inkgraph.cli", "render", str(g), "-o", str(png), "--size", "96x80"], capture_output=True, text=True, env=env, cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    assert (np.asarray(Image.open(png).convert("L")) < 128).any()


def test_plugin_own_tests_pass(plugin_path, tmp_path):
    p = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", str(PLUGIN / "tests")],
                       capture_output=True, text=True, env=_env(plugin_path), cwd=tmp_path)
    assert p.returncode == 0, p.stdout + p.stderr
