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

EXAMPLES = Path(__file__).resolve().parent.parent / "docs" / "examples"
PLUGIN = EXAMPLES / "inkgraph-outline"
LANDMARKS = EXAMPLES / "inkgraph-landmarks"


def _install(tmp_path_factory, package: Path) -> Path:
    target = tmp_path_factory.mktemp("plugin")
    subprocess.run(
        [sys.executable, "-m", "pip", "install", "-q", "--no-deps", "--no-build-isolation", "--target", str(target), str(package)],
        check=True, capture_output=True,
    )
    return target


@pytest.fixture(scope="module")
def plugin_path(tmp_path_factory):
    return _install(tmp_path_factory, PLUGIN)


@pytest.fixture(scope="module")
def landmarks_path(tmp_path_factory):
    return _install(tmp_path_factory, LANDMARKS)


def _env(*plugin_paths):
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(p) for p in plugin_paths] + [p for p in env.get("PYTHONPATH", "").split(os.pathsep) if p])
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


def _landmarks_graph() -> dict:
    doc = ball_graph()
    doc["nodes"] += [
        {"id": "marks", "type": "LandmarkSource", "params": {"points": [[0.0, 0.0, 0.0]]}},
        {"id": "dots", "type": "LandmarkDots", "params": {"size": 12}},
    ]
    doc["links"] += [{"from": "marks.landmarks", "to": "dots.landmarks"}, {"from": "dots.ink", "to": "out.layers"}]
    doc["nodes"] = [n for n in doc["nodes"] if n["id"] not in ("ao", "hatch")]   # the dot alone on paper
    doc["links"] = [l for l in doc["links"] if "ao." not in l["from"] + l["to"] and "hatch." not in l["from"] + l["to"]]
    return doc


def test_a_plugin_port_type_links_its_nodes_and_renders(landmarks_path, write_graph, tmp_path):
    env = _env(landmarks_path)
    g = write_graph(_landmarks_graph())
    png = tmp_path / "dots.png"
    p = subprocess.run([sys.executable, "-m", "inkgraph.cli", "render", str(g), "-o", str(png), "--size", "96x80"],
                       capture_output=True, text=True, env=env, cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    ink = np.asarray(Image.open(png).convert("L")) < 128
    ys, xs = np.nonzero(ink)
    # the ball's centre, the world origin, is the scene's centre: a 12-pixel dot mid-frame
    assert abs(xs.mean() - 47.5) < 1.5 and abs(ys.mean() - 39.5) < 1.5
    assert 10 <= xs.max() - xs.min() + 1 <= 13 and 90 < ink.sum() < 140


def test_a_plugin_port_type_is_checked_on_links(landmarks_path, write_graph, tmp_path):
    doc = _landmarks_graph()
    doc["links"].append({"from": "marks.landmarks", "to": "out.cut"})     # Landmarks into a Mask input
    g = write_graph(doc)
    p = subprocess.run([sys.executable, "-m", "inkgraph.cli", "validate", str(g)], capture_output=True, text=True,
                       env=_env(landmarks_path), cwd=tmp_path)
    assert p.returncode == 2
    assert p.stderr == "error: link 'marks.landmarks' -> 'out.cut': output type Landmarks does not fit input 'cut' of type Mask\n"


def test_plugin_with_a_port_type_passes_its_own_tests(landmarks_path, tmp_path):
    p = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", str(LANDMARKS / "tests")],
                       capture_output=True, text=True, env=_env(landmarks_path), cwd=tmp_path)
    assert p.returncode == 0, p.stdout + p.stderr
