"""Montages of named views with panel letters, side-by-side stereo pairs, transparent backgrounds."""
from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest
from PIL import Image

from inkgraph.annotations import orientation_letters
from inkgraph.errors import ParamError
from inkgraph.montage import parse_views, render_montage, transparent, view_for
from inkgraph.view import View

SIZE = (120, 100)


def _doc():
    return {
        "format_version": 1, "title": "bundles",
        "nodes": [
            {"id": "tracts", "type": "StreamlinesSource", "params": {"path": "builtin:bundles/all_bundles.trx"}},
            {"id": "sel", "type": "StreamlineSelect", "params": {"min_length": 20}},
            {"id": "fibers", "type": "FiberRender", "params": {"bundles": {"cst_r": {"emphasis": "context"}}}},
            {"id": "composite", "type": "Composite", "params": {"style": "screen"}},
            {"id": "annotate", "type": "Annotate", "params": {"orientation": True, "font_size": 9}},
        ],
        "links": [
            {"from": "tracts.streamlines", "to": "sel.streamlines"},
            {"from": "sel.streamlines", "to": "fibers.streamlines"},
            {"from": "fibers.fibers", "to": "composite.fibers"},
            {"from": "composite.image", "to": "annotate.image"},
        ],
        "view": {"zoom": 1.1}, "output": "annotate.image", "settings": {"size": list(SIZE), "ssaa": 1},
    }


def _graph():
    from inkgraph.graphfile import graph_from_dict

    return graph_from_dict(_doc())


def test_views_are_parsed_and_checked():
    assert parse_views("lateral, medial,superior") == ["lateral", "medial", "superior"]
    with pytest.raises(ParamError, match=r"^--views 'lateral,sideways': unknown view 'sideways' \(views: lateral, "):
        parse_views("lateral,sideways")
    with pytest.raises(ParamError, match="name at least one view"):
        parse_views(" , ")


@pytest.mark.parametrize("name, edges", [
    ("lateral", {"left": "A", "right": "P", "top": "S"}), ("lateral_right", {"left": "P", "right": "A", "top": "S"}),
    ("anterior", {"left": "R", "right": "L", "top": "S"}), ("posterior", {"left": "L", "right": "R", "top": "S"}),
    ("superior", {"top": "A", "bottom": "P"}), ("inferior", {"top": "A", "bottom": "P"}),
])
def test_named_views_look_from_where_they_say(name, edges):
    from inkgraph.camera import make_camera

    base = View(zoom=1.7, projection="orthographic")
    v = view_for(base, name)
    assert v.zoom == 1.7 and v.projection == "orthographic"
    cam = make_camera(v, [np.array([[-50, -50, -50], [50, 50, 50.0]])], SIZE, 1.0)
    got = orientation_letters(cam)
    assert {k: got[k] for k in edges} == edges


def test_a_montage_is_its_views_side_by_side_computing_the_shared_work_once(gl):
    from inkgraph.executor import Executor, FrameRequest
    from inkgraph.output import render_frame

    g = _graph()
    req = FrameRequest.make(g)
    ex = Executor(g)
    views = ["lateral", "posterior", "superior"]
    img = render_montage(ex, req, views)
    counts = ex.run_counts()
    ex.release()
    assert img.shape == (SIZE[1], 3 * SIZE[0], 4)
    assert counts["tracts"] == 1 and counts["sel"] == 1                    # view-independent: once
    assert counts["fibers"] == 3 and counts["annotate"] == 3
    for i, v in enumerate(views):
        ex = Executor(g)
        alone = render_frame(ex, dataclasses.replace(req, view=view_for(req.view, v)))
        ex.release()
        panel = img[:, i * SIZE[0]:(i + 1) * SIZE[0]]
        letter = np.zeros(SIZE[::-1], bool)
        letter[:26, :40] = True                                              # (a), (b), (c)
        assert np.array_equal(panel[~letter], alone[~letter])
        assert (panel[:26, :40, 0] < 128).any() and not np.array_equal(panel[:26, :40], alone[:26, :40])
    assert not np.array_equal(img[:, :SIZE[0]], img[:, SIZE[0]:2 * SIZE[0]])


def test_a_side_by_side_stereo_pair_is_the_two_eyes(gl):
    from inkgraph.executor import Executor, FrameRequest
    from inkgraph.output import render_frame

    g = _graph()
    req = FrameRequest.make(g)
    ex = Executor(g)
    pair = render_montage(ex, req, ["left_eye", "right_eye"], letters=False)
    left = render_frame(ex, dataclasses.replace(req, eye=-1))
    right = render_frame(ex, dataclasses.replace(req, eye=1))
    ex.release()
    assert np.array_equal(pair[:, :SIZE[0]], left) and np.array_equal(pair[:, SIZE[0]:], right)
    assert not np.array_equal(left, right)


def test_transparent_paper_keeps_the_inks_coverage():
    img = np.array([[[255, 255, 255, 255], [0, 0, 0, 255], [140, 140, 140, 255], [255, 0, 0, 255], [255, 128, 128, 255]]], np.uint8)
    t = transparent(img)
    assert t[0, 0, 3] == 0 and tuple(t[0, 1]) == (0, 0, 0, 255)
    assert tuple(t[0, 2]) == (0, 0, 0, 115)                                  # 55 % gray: black at 45 %
    assert tuple(t[0, 3]) == (255, 0, 0, 255)
    # laid over white paper again, every pixel is what it was
    a = t[..., 3:].astype(float) / 255
    back = t[..., :3] * a + 255 * (1 - a)
    assert np.abs(back - img[..., :3]).max() <= 1


def test_the_command_line_writes_montages_and_transparent_images(tmp_path, capsys):
    from inkgraph.cli import main

    graph = tmp_path / "g.json"
    graph.write_text(json.dumps(_doc()))
    code = main(["render", str(graph), "-o", str(tmp_path / "m.png"), "--views", "lateral,superior", "-q"])
    assert code == 0 and Image.open(tmp_path / "m.png").size == (2 * SIZE[0], SIZE[1])
    for suffix in ("png", "tif"):
        out = tmp_path / f"t.{suffix}"
        assert main(["render", str(graph), "-o", str(out), "--transparent", "-q"]) == 0
        im = Image.open(out)
        assert im.mode == "RGBA"
        a = np.asarray(im)[..., 3]
        assert a[0, 0] == 0 and a.max() == 255 and (a == 0).mean() > 0.5
    doc = _doc()
    doc["settings"]["views"] = "lateral,posterior,superior"                 # a montage preset
    graph.write_text(json.dumps(doc))
    assert main(["render", str(graph), "-o", str(tmp_path / "p.png"), "-q"]) == 0
    assert Image.open(tmp_path / "p.png").size == (3 * SIZE[0], SIZE[1])
    assert main(["render", str(graph), "-o", str(tmp_path / "c.png"), "--views", "current", "-q"]) == 0
    assert Image.open(tmp_path / "c.png").size == SIZE
    code = main(["render", str(graph), "-o", str(tmp_path / "x.png"), "--views", "lateral,sideways"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and err[0].startswith("error: --views 'lateral,sideways': unknown view 'sideways'")
    assert not (tmp_path / "x.png").exists()
