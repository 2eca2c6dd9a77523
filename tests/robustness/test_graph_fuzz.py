"""Property-based: any graph document either loads and validates, or raises an
InkgraphError whose every line names the node, link or key at fault."""
from __future__ import annotations

import copy
import json
import os
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings, strategies as st

from inkgraph import InkgraphError
from inkgraph.graphfile import graph_from_dict, load_graph
from inkgraph.resources import presets_root

# CI runs a few hundred examples per property; a longer run:
#   INKGRAPH_FUZZ_EXAMPLES=20000 pytest tests/robustness/test_graph_fuzz.py
SCALE = int(os.environ.get("INKGRAPH_FUZZ_EXAMPLES", "0")) or None

PRESETS = [json.loads(p.read_text()) for p in sorted(presets_root().glob("*.json"))]

json_scalars = st.none() | st.booleans() | st.integers(-10**6, 10**6) | st.floats(allow_nan=True, allow_infinity=True) | st.text(max_size=12)
json_values = st.recursive(json_scalars, lambda c: st.lists(c, max_size=4) | st.dictionaries(st.text(max_size=8), c, max_size=4), max_leaves=12)

WHERE = ("node ", "link ", "graph", "output", "view", "g.json", "nodes[", "links[", "--set")


def _check(doc):
    try:
        g = graph_from_dict(doc, source="g.json")
        problems = g.validate(check_data=False)
    except InkgraphError as e:
        lines = e.lines()
        assert lines and all(any(w in line for w in WHERE) for line in lines), lines
        return
    for p in problems:
        assert any(w in str(p) for w in WHERE), str(p)


def _paths(doc, prefix=()):
    yield prefix
    if isinstance(doc, dict):
        for k, v in doc.items():
            yield from _paths(v, prefix + (k,))
    elif isinstance(doc, list):
        for i, v in enumerate(doc):
            yield from _paths(v, prefix + (i,))


@st.composite
def mutated_presets(draw):
    doc = copy.deepcopy(draw(st.sampled_from(PRESETS)))
    for _ in range(draw(st.integers(1, 4))):
        paths = list(_paths(doc))
        path = draw(st.sampled_from(paths))
        if not path:
            continue
        parent = doc
        for k in path[:-1]:
            parent = parent[k]
        action = draw(st.sampled_from(["replace", "delete", "insert"]))
        key = path[-1]
        if action == "replace":
            parent[key] = draw(json_values)
        elif action == "delete":
            del parent[key]
        elif isinstance(parent, dict):
            parent[draw(st.text(max_size=8))] = draw(json_values)
        else:
            parent.insert(key, draw(json_values))
    return doc


@settings(max_examples=SCALE or 400, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(mutated_presets())
def test_mutated_presets_load_or_fail_clearly(doc):
    _check(doc)


@settings(max_examples=SCALE or 300, deadline=None)
@given(json_values)
def test_arbitrary_json_loads_or_fails_clearly(doc):
    _check(doc)


@settings(max_examples=SCALE or 200, deadline=None)
@given(st.binary(max_size=300))
def test_arbitrary_bytes_fail_clearly(tmp_path_factory, raw):
    p = tmp_path_factory.mktemp("fuzz") / "g.json"
    p.write_bytes(raw)
    try:
        load_graph(p)
    except InkgraphError as e:
        assert all(str(p) in line for line in e.lines())


def test_a_huge_file_is_refused_before_parsing(tmp_path):
    p = tmp_path / "big.json"
    with open(p, "wb") as f:
        f.write(b'{"format_version": 1, "nodes": [], "pad": "')
        f.write(b"x" * (100 * 1024 * 1024))
        f.write(b'"}')
    with pytest.raises(InkgraphError, match=r"too large for a graph file"):
        load_graph(p)


@pytest.mark.parametrize(
    "content,message",
    [
        (b'{"format_version": 2, "nodes": []}', "format_version 2 is newer than this inkgraph reads (1); upgrade inkgraph"),
        (b'{"format_version": "1", "nodes": []}', "unsupported format_version '1' (this inkgraph reads version 1)"),
        (b'{"nodes": []}', "missing 'format_version' (this inkgraph reads version 1)"),
        (b'{"format_version": 1, "nodes": [{"id": "a", "type": "GBuffer"}, {"id": "a", "type": "SSAO"}]}', "node 'a': duplicate node id"),
        (b'{"format_version": 1, "nodes": [], "title": "\xe9t\xe9"}', "not UTF-8 text (byte 0xe9 at offset 45)"),
        (b'{"format_version": 1, "nodes": ' + b"[" * 50000 + b"]" * 50000 + b"}", "JSON nested too deeply"),
    ],
)
def test_named_bad_graph_files(tmp_path, content, message):
    p = tmp_path / "g.json"
    p.write_bytes(content)
    with pytest.raises(InkgraphError) as e:
        load_graph(p)
    assert any(message in line and str(p) in line for line in e.value.lines()), e.value.lines()


def test_node_types_resolve_only_through_the_registry(tmp_path):
    doc = {"format_version": 1, "nodes": [{"id": "x", "type": "builtins.eval", "params": {"path": "__import__('os')"}}]}
    g = graph_from_dict(doc)
    assert [str(p) for p in g.validate()] == ["node 'x': unknown node type 'builtins.eval'"]
