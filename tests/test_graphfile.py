"""Graph files: JSON round trip, atomic save, schema, builtin paths."""
from __future__ import annotations

import json
import os

import jsonschema
import pytest

import inkgraph
from inkgraph import DataError, GraphError
from inkgraph.graphfile import graph_schema, load_graph, save_graph
from inkgraph.resources import presets_root, resolve_path

from conftest import ball_graph


def test_round_trip(tmp_path):
    p = tmp_path / "g.json"
    p.write_text(json.dumps(ball_graph()))
    g1 = load_graph(p)
    save_graph(g1, tmp_path / "h.json")
    g2 = load_graph(tmp_path / "h.json")
    assert g1 == g2
    save_graph(g2, tmp_path / "i.json")
    assert (tmp_path / "h.json").read_text() == (tmp_path / "i.json").read_text()


def test_presets_round_trip_and_match_the_schema(tmp_path):
    schema = graph_schema()
    presets = sorted(presets_root().glob("*.json"))
    assert presets
    for preset in presets:
        doc = json.loads(preset.read_text())
        jsonschema.validate(doc, schema)
        g = load_graph(preset)
        assert g.validate(check_data=False) == []
        save_graph(g, tmp_path / preset.name)
        assert load_graph(tmp_path / preset.name) == g


def test_schema_rejects_what_the_loader_rejects():
    doc = ball_graph()
    doc["links"][0]["from"] = "no-port"
    with pytest.raises(jsonschema.ValidationError):
        jsonschema.validate(doc, graph_schema())


def test_failed_save_keeps_the_old_file(tmp_path, monkeypatch):
    p = tmp_path / "g.json"
    p.write_text(json.dumps(ball_graph()))
    g = load_graph(p)
    before = p.read_bytes()
    g.add_node("extra", "GBuffer")

    def boom(*a, **k):
        raise OSError("disk full")

    monkeypatch.setattr(os, "fsync", boom)
    with pytest.raises(OSError, match="disk full"):
        save_graph(g, p)
    assert p.read_bytes() == before
    assert [f.name for f in tmp_path.iterdir()] == ["g.json"]  # no temporary file left


def test_save_into_a_missing_folder_is_a_data_error(tmp_path):
    g = inkgraph.Graph()
    with pytest.raises(DataError, match="does not exist"):
        save_graph(g, tmp_path / "nope" / "g.json")


@pytest.mark.parametrize(
    "content,message",
    [
        (b"\xff\xfe{}", "not UTF-8 text (byte 0xff at offset 0)"),
        (b'{"format_version": 1, "nodes": [', "line 1 column 33: invalid JSON: Expecting value"),
        (b"[1, 2]", "top level must be a JSON object, not list"),
        (b"[" * 100000 + b"]" * 100000, "JSON nested too deeply"),
    ],
)
def test_unreadable_graph_files(tmp_path, content, message):
    p = tmp_path / "g.json"
    p.write_bytes(content)
    with pytest.raises((DataError, GraphError)) as e:
        load_graph(p)
    assert message in str(e.value)
    assert str(p) in str(e.value)


def test_missing_graph_file(tmp_path):
    with pytest.raises(DataError, match="no such file"):
        load_graph(tmp_path / "none.json")


def test_paths_resolve_against_the_graph_folder(tmp_path):
    assert resolve_path("a/b.nii", tmp_path) == tmp_path / "a" / "b.nii"
    assert resolve_path("builtin:icbm152_2009a/t1.nii.gz", tmp_path).is_file()
    with pytest.raises(DataError, match="inside the bundled data"):
        resolve_path("builtin:../../etc/passwd", tmp_path)


def test_loading_runs_no_code(tmp_path):
    doc = ball_graph()
    doc["nodes"][0]["type"] = "os.system"
    doc["nodes"][1]["params"]["threshold"] = "__import__('os').system('touch pwned')"
    p = tmp_path / "g.json"
    p.write_text(json.dumps(doc))
    g = load_graph(p)
    msgs = [str(x) for x in g.validate()]
    assert "node 'vol': unknown node type 'os.system'" in msgs
    assert not (tmp_path / "pwned").exists()
