"""Graph validation: every problem in one pass, each naming the node and port or parameter."""
from __future__ import annotations

import copy

import pytest

from inkgraph import GraphError
from inkgraph.graphfile import graph_from_dict

from conftest import ball_graph


def problems(doc: dict) -> list[str]:
    g = graph_from_dict(doc)
    return [str(p) for p in g.validate(check_data=False)]


def test_the_ball_graph_is_valid():
    assert problems(ball_graph()) == []


def mutate(fn) -> dict:
    doc = copy.deepcopy(ball_graph())
    fn(doc)
    return doc


def test_unknown_node_type():
    doc = mutate(lambda d: d["nodes"][4].update(type="HatchLayr"))
    msgs = problems(doc)
    assert "node 'hatch': unknown node type 'HatchLayr' (did you mean 'HatchLayer'?)" in msgs


def test_unknown_parameter():
    doc = mutate(lambda d: d["nodes"][4]["params"].update(spacng=3))
    assert problems(doc) == ["node 'hatch' (HatchLayer): unknown parameter 'spacng' (did you mean 'spacing'?)"]


def test_parameter_of_the_wrong_type_and_out_of_range():
    doc = mutate(lambda d: d["nodes"][4]["params"].update(spacing="wide", width=-1))
    msgs = problems(doc)
    assert "node 'hatch' (HatchLayer): parameter 'spacing' = 'wide': Input should be a valid number, unable to parse string as a number" in msgs
    assert "node 'hatch' (HatchLayer): parameter 'width' = -1: Input should be greater than or equal to 0.5" in msgs


def test_link_to_a_missing_node_and_port():
    def f(d):
        d["links"].append({"from": "nowhere.mesh", "to": "gb.meshes"})
        d["links"].append({"from": "iso.surface", "to": "gb.meshes"})
    msgs = problems(mutate(f))
    assert "link 'nowhere.mesh' -> 'gb.meshes': no node 'nowhere'" in msgs
    assert "link 'iso.surface' -> 'gb.meshes': node 'iso' (IsoExtract) has no output 'surface' (outputs: mesh)" in msgs


def test_link_between_incompatible_types():
    doc = mutate(lambda d: d["links"].append({"from": "iso.mesh", "to": "hatch.ao"}))
    assert problems(doc) == ["link 'iso.mesh' -> 'hatch.ao': output type Mesh does not fit input 'ao' of type Texture"]


def test_subtypes_fit_their_supertype():
    # a Mask output may feed a Texture input
    doc = mutate(lambda d: d["links"].__setitem__(4, {"from": "hatch.ink", "to": "hatch.ao"}))
    msgs = problems(doc)
    assert not any("does not fit" in m for m in msgs)


def test_required_input_unconnected():
    doc = mutate(lambda d: d["links"].pop(3))  # gb.gbuffer -> hatch.gbuffer
    assert problems(doc) == ["node 'hatch' (HatchLayer): required input 'gbuffer' (GBuffer) is not connected"]


def test_two_links_into_one_input():
    def f(d):
        d["nodes"].append({"id": "gb2", "type": "GBuffer", "params": {}})
        d["links"].append({"from": "iso.mesh", "to": "gb2.meshes"})
        d["links"].append({"from": "gb2.gbuffer", "to": "hatch.gbuffer"})
    assert problems(mutate(f)) == [
        "node 'hatch' (HatchLayer): input 'gbuffer' has 2 links (from 'gb.gbuffer', 'gb2.gbuffer'); it takes one"
    ]


def test_multiple_input_takes_several_links():
    def f(d):
        d["nodes"].append({"id": "iso2", "type": "IsoExtract", "params": {"threshold": 20, "object_id": 2}})
        d["links"].append({"from": "vol.volume", "to": "iso2.volume"})
        d["links"].append({"from": "iso2.mesh", "to": "gb.meshes"})
    assert problems(mutate(f)) == []


def test_cycle_names_its_nodes():
    def f(d):
        d["nodes"].append({"id": "c2", "type": "Composite", "params": {}})
        d["links"].append({"from": "out.image", "to": "c2.layers"})
        d["links"].append({"from": "c2.image", "to": "out.layers"})
    msgs = problems(mutate(f))
    assert any(m.startswith("graph: cycle through nodes ") and "'out'" in m and "'c2'" in m for m in msgs), msgs
    # Image does not fit a Mask input either: both problems are reported in one pass
    assert any("does not fit" in m for m in msgs)


def test_every_problem_in_one_pass():
    def f(d):
        d["nodes"][0]["type"] = "Nope"
        d["nodes"][4]["params"]["width"] = 100
        d["links"].append({"from": "ghost.x", "to": "out.layers"})
    msgs = problems(mutate(f))
    assert len(msgs) >= 3


def test_bad_output_reference():
    doc = mutate(lambda d: d.update(output="out.picture"))
    assert problems(doc) == ["output 'out.picture': node 'out' has no output 'picture' (outputs: image)"]


def test_duplicate_node_ids_are_refused_at_load():
    doc = mutate(lambda d: d["nodes"].append({"id": "iso", "type": "IsoExtract", "params": {}}))
    with pytest.raises(GraphError, match="node 'iso': duplicate node id"):
        graph_from_dict(doc, source="g.json")


@pytest.mark.parametrize(
    "change,message",
    [
        (lambda d: d.pop("format_version"), "g.json: missing 'format_version' (this inkgraph reads version 1)"),
        (lambda d: d.update(format_version=9), "g.json: format_version 9 is newer than this inkgraph reads (1); upgrade inkgraph"),
        (lambda d: d["nodes"][1].update(id="bad.id"), "g.json: nodes[1].id (node 'bad.id'): String should match pattern"),
        (lambda d: d["links"][0].update(to="iso"), "g.json: links[0].to: String should match pattern"),
        (lambda d: d.update(extra=1), "g.json: extra: Extra inputs are not permitted"),
        (lambda d: d["view"].update(zoom=0), "g.json: view.zoom: Input should be greater than 0"),
    ],
)
def test_document_errors_name_the_key(change, message):
    doc = mutate(change)
    with pytest.raises(GraphError) as e:
        graph_from_dict(doc, source="g.json")
    assert any(line.startswith(message) for line in e.value.lines()), e.value.lines()


def test_missing_data_file_is_a_validation_problem(tmp_path):
    g = graph_from_dict(ball_graph("missing.nii.gz"), base_dir=tmp_path)
    msgs = [str(p) for p in g.validate()]
    assert msgs == [f"node 'vol' (VolumeSource): {tmp_path / 'missing.nii.gz'}: no such file"]
