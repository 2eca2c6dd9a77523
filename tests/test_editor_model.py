"""The editor's model without a window: every edit and its undo, refused links and
parameters with their messages, save, load and autosave recovery."""
from __future__ import annotations

import json
import os

import pytest

from inkgraph.nodes import HatchLayer

from inkgraph import DataError, GraphError, ParamError
from inkgraph.editor import EditorModel, auto_layout
from inkgraph.editor.params import format_text_value, parse_text_value, widget_specs
from inkgraph.graph import Link
from inkgraph.graphfile import graph_to_dict, load_graph
from inkgraph.registry import default_registry
from inkgraph.resources import presets_root

from conftest import ball_graph


@pytest.fixture
def model(write_graph, tmp_path):
    path = write_graph(ball_graph())
    return EditorModel.open(path, recovery_root=tmp_path / "recovery")


def doc(m: EditorModel) -> dict:
    return graph_to_dict(m.graph)


# ------------------------------------------------------------------ edits + undo
def test_add_node_and_undo_redo(model):
    before = doc(model)
    nid = model.add_node("HatchLayer", (300, 420))
    assert nid == "hatch_layer"
    spec = model.graph.nodes[nid]
    assert (spec.type, spec.params, spec.editor) == ("HatchLayer", {}, {"pos": [300, 420]})
    assert model.dirty and model.undo_label == "Add HatchLayer 'hatch_layer'"
    assert model.add_node("HatchLayer") == "hatch_layer_2"
    assert model.undo() and model.undo()
    assert doc(model) == before and not model.dirty
    assert model.redo()
    assert "hatch_layer" in model.graph.nodes and "hatch_layer_2" not in model.graph.nodes
    assert model.redo() and not model.redo()


def test_add_unknown_type_is_refused(model):
    with pytest.raises(GraphError) as e:
        model.add_node("Hatching")
    assert str(e.value) == "add node: unknown node type 'Hatching'"
    assert not model.can_undo


def test_first_image_output_becomes_the_figure(tmp_path):
    m = EditorModel(recovery_root=tmp_path)
    m.add_node("VolumeSource")
    assert m.graph.output is None
    m.add_node("Composite")
    assert m.graph.output == "composite.image"
    m.undo()
    assert m.graph.output is None


def test_delete_node_takes_its_links_and_undo_restores_both(model):
    before = doc(model)
    assert model.delete_nodes(["gb"]) == ["gb"]
    assert "gb" not in model.graph.nodes
    assert not [l for l in model.graph.links if "gb" in (l.src, l.dst)]
    assert len(model.graph.links) == len(before["links"]) - 3
    model.undo()
    assert doc(model) == before  # node order and link order too


def test_duplicate_copies_params_and_inner_links(model):
    model.move_nodes({"ao": (100, 100), "hatch": (300, 100)})
    new = model.duplicate(["ao", "hatch"])
    assert new == ["ssao", "hatch_layer"]
    g = model.graph
    assert g.nodes["ssao"].params == {"radius": 6.0, "samples": 8}
    assert g.nodes["hatch_layer"].params == {"spacing": 6.0, "width": 1.5}
    assert g.nodes["ssao"].editor["pos"] == [140, 140] and g.nodes["hatch_layer"].editor["pos"] == [340, 140]
    # the link between the copies is copied, the links from outside are not
    assert Link("ssao", "ao", "hatch_layer", "ao") in g.links
    assert [l for l in g.links if l.dst == "hatch_layer"] == [Link("ssao", "ao", "hatch_layer", "ao")]
    assert model.undo_label == "Duplicate"
    model.undo()
    assert "ssao" not in g.nodes and "hatch_layer" not in g.nodes


def test_copy_paste_at_a_position(model):
    text = model.copy(["iso"])
    assert json.loads(text)["nodes"][0]["type"] == "IsoExtract"
    new = model.paste(text, pos=(500, 60))
    assert new == ["iso_extract"]
    assert model.graph.nodes["iso_extract"].params == {"threshold": 50.0, "smooth": 0.0}
    assert model.graph.nodes["iso_extract"].editor["pos"] == [500, 60]
    assert model.selection == ["iso_extract"]
    model.undo()
    assert "iso_extract" not in model.graph.nodes


def test_paste_of_other_text_is_refused(model):
    with pytest.raises(GraphError) as e:
        model.paste("hello")
    assert str(e.value) == "paste: the clipboard holds no inkgraph nodes"
    assert not model.can_undo


def test_link_unlink_and_undo(model):
    model.add_node("HatchLayer")
    link = model.connect("gb.gbuffer", "hatch_layer.gbuffer")
    assert link in model.graph.links and model.undo_label == "Link gb.gbuffer -> hatch_layer.gbuffer"
    model.undo()
    assert link not in model.graph.links
    model.redo()
    model.disconnect(link)
    assert link not in model.graph.links and model.undo_label == "Unlink gb.gbuffer -> hatch_layer.gbuffer"
    model.undo()
    assert link in model.graph.links


@pytest.mark.parametrize(
    "src,dst,message",
    [
        ("iso.mesh", "hatch.gbuffer",
         "link 'iso.mesh' -> 'hatch.gbuffer': output type Mesh does not fit input 'gbuffer' of type GBuffer"),
        ("ao.ao", "hatch.gbuffer",
         "link 'ao.ao' -> 'hatch.gbuffer': output type Texture does not fit input 'gbuffer' of type GBuffer"),
        ("gb.gbuffer", "hatch.gbuffer", "link 'gb.gbuffer' -> 'hatch.gbuffer': these ports are already linked"),
        ("ao.ao", "hatch.ao",
         "link 'ao.ao' -> 'hatch.ao': these ports are already linked"),
        ("out.image", "out.layers",
         "link 'out.image' -> 'out.layers': output type Image does not fit input 'layers' of type Mask"),
        ("hatch.ink", "hatch.ao", "link 'hatch.ink' -> 'hatch.ao': a node cannot feed itself (cycle 'hatch' -> 'hatch')"),
        ("hatch.ink", "gb.meshes", "link 'hatch.ink' -> 'gb.meshes': output type Mask does not fit input 'meshes' of type Mesh"),
        ("iso.volume", "gb.meshes",
         "link 'iso.volume' -> 'gb.meshes': node 'iso' (IsoExtract) has no output 'volume' (outputs: mesh)"),
        ("ghost.mesh", "gb.meshes", "link 'ghost.mesh' -> 'gb.meshes': no node 'ghost'"),
        ("iso", "gb.meshes", "link 'iso' -> 'gb.meshes': 'iso' is not of the form 'NODE.PORT'"),
    ],
)
def test_refused_links_say_why(model, src, dst, message):
    before = doc(model)
    with pytest.raises(GraphError) as e:
        model.connect(src, dst)
    assert str(e.value) == message
    assert doc(model) == before and not model.can_undo


def test_second_link_into_a_single_input_is_refused(model):
    model.add_node("GBuffer")
    model.connect("iso.mesh", "gbuffer.meshes")
    with pytest.raises(GraphError) as e:
        model.connect("gbuffer.gbuffer", "hatch.gbuffer")
    assert str(e.value) == ("link 'gbuffer.gbuffer' -> 'hatch.gbuffer': input 'hatch.gbuffer' takes one link "
                            "and already has one from 'gb.gbuffer'; unlink it first")
    # a multiple input takes a second link
    model.add_node("IsoExtract")
    model.connect("vol.volume", "iso_extract.volume")
    model.connect("iso_extract.mesh", "gb.meshes")


def test_cycle_is_refused_with_its_path(model):
    model.add_node("HatchLayer")
    model.connect("ao.ao", "hatch_layer.ao")
    # hatch_layer.ink is a Mask, which fits SSAO nowhere; make a cycle through Texture inputs
    model.add_node("HatchLayer")
    model.connect("hatch_layer.ink", "hatch_layer_2.ao")
    with pytest.raises(GraphError) as e:
        model.connect("hatch_layer_2.ink", "hatch_layer.ao")
    assert str(e.value).startswith("link 'hatch_layer_2.ink' -> 'hatch_layer.ao': ")
    model.disconnect(Link("ao", "ao", "hatch_layer", "ao"))
    with pytest.raises(GraphError) as e:
        model.connect("hatch_layer_2.ink", "hatch_layer.ao")
    assert str(e.value) == ("link 'hatch_layer_2.ink' -> 'hatch_layer.ao': it would make a cycle "
                            "'hatch_layer' -> 'hatch_layer_2' -> 'hatch_layer'")


def test_move_is_one_undo_step(model):
    model.move_nodes({"vol": (10, 20), "iso": (200, 20)})
    assert model.graph.nodes["vol"].editor["pos"] == [10, 20]
    assert model.undo_label == "Move 2 nodes"
    model.move_nodes({"vol": (10, 20)})  # no change: no command
    assert model.undo_label == "Move 2 nodes"
    model.undo()
    assert "pos" not in model.graph.nodes["vol"].editor and not model.dirty


# ----------------------------------------------------------------------- params
def test_param_change_and_undo(model):
    assert model.set_param("hatch", "spacing", 9) == 9.0  # stored as the model's float
    assert model.graph.nodes["hatch"].params["spacing"] == 9.0
    assert model.set_param("hatch", "lit", 0.5) == 0.5
    assert model.undo_label == "Set hatch.lit = 0.5"
    model.undo()
    assert "lit" not in model.graph.nodes["hatch"].params  # back to the default, key and all
    model.undo()
    assert model.graph.nodes["hatch"].params["spacing"] == 6.0
    assert model.param_value("hatch", "lit") == 0.8  # the default, as shown by the widget


def test_an_orbit_drag_is_a_view_gesture(model):
    model.set_view(coalesce=True, azimuth=40.0)
    model.set_view(coalesce=True, azimuth=45.0)
    assert model.gesture == ("view",)               # the editor previews with levels of detail meanwhile
    model.end_gesture()
    assert model.gesture is None


def test_slider_drag_is_one_undo_step(model):
    assert model.gesture is None
    for v in (7.0, 8.0, 9.5):
        model.set_param("hatch", "spacing", v, coalesce=True)
        assert model.gesture is not None and model.gesture != ("view",)
    model.end_gesture()
    assert model.gesture is None
    model.set_param("hatch", "spacing", 12.0, coalesce=True)
    model.end_gesture()
    assert model.undo()
    assert model.graph.nodes["hatch"].params["spacing"] == 9.5
    assert model.undo()
    assert model.graph.nodes["hatch"].params["spacing"] == 6.0
    assert not model.dirty


@pytest.mark.parametrize(
    "node,name,value,message",
    [
        ("hatch", "spacing", 0.5,
         "node 'hatch' (HatchLayer): parameter 'spacing' = 0.5 refused: Input should be greater than or equal to 1.5; it stays 6.0"),
        ("hatch", "width", "thick",
         "node 'hatch' (HatchLayer): parameter 'width' = 'thick' refused: Input should be a valid number, unable to parse string as a number; it stays 1.5"),
        ("hatch", "directions", [[0, 0, 0]],
         "node 'hatch' (HatchLayer): parameter 'directions' = [[0, 0, 0]] refused: direction 0 is the zero vector; "
         "it stays [[0.0, 0.0, 1.0], [1.0, 0.0, 0.3]]"),
        ("hatch", "directions", [],
         "node 'hatch' (HatchLayer): parameter 'directions' = [] refused: List should have at least 1 item after validation, not 0; "
         "it stays [[0.0, 0.0, 1.0], [1.0, 0.0, 0.3]]"),
        ("ao", "samples", 65,
         "node 'ao' (SSAO): parameter 'samples' = 65 refused: Input should be less than or equal to 64; it stays 8"),
        ("vol", "path", "",
         "node 'vol' (VolumeSource): parameter 'path' = '' refused: String should have at least 1 character; it stays 'ball.nii.gz'"),
        ("hatch", "colour", 1,
         "node 'hatch' (HatchLayer): no parameter 'colour' (parameters: " + ", ".join(HatchLayer.Params.model_fields) + ")"),
    ],
)
def test_rejected_param_keeps_the_old_value(model, node, name, value, message):
    before = doc(model)
    with pytest.raises(ParamError) as e:
        model.set_param(node, name, value)
    assert str(e.value) == message
    assert doc(model) == before and not model.can_undo and not model.dirty


def test_view_change_is_validated_and_undoable(model):
    model.set_view(coalesce=True, azimuth=40.0)
    model.set_view(coalesce=True, azimuth=50.0, elevation=10.0)
    model.end_gesture()
    assert (model.graph.view.azimuth, model.graph.view.elevation) == (50.0, 10.0)
    with pytest.raises(ParamError) as e:
        model.set_view(elevation=100.0)
    assert str(e.value) == "view: elevation = 100.0 refused: Input should be less than or equal to 90; it stays 10.0"
    model.undo()
    assert (model.graph.view.azimuth, model.graph.view.elevation) == (30.0, 20.0)


def test_set_output(model):
    model.set_output("hatch.ink")
    assert model.graph.output == "hatch.ink"
    with pytest.raises(GraphError) as e:
        model.set_output("hatch.paper")
    assert str(e.value) == "output 'hatch.paper': no node 'hatch' with an output 'paper'"
    model.undo()
    assert model.graph.output == "out.image"


def test_problems_are_attached_to_their_nodes(model):
    model.add_node("HatchLayer")
    by_node, general = model.problems_by_node()
    assert by_node == {"hatch_layer": ["required input 'gbuffer' (GBuffer) is not connected"]}
    assert general == []


def test_unknown_node_type_is_kept_but_not_editable(write_graph, tmp_path):
    d = ball_graph()
    d["nodes"].append({"id": "plug", "type": "FancyPlugin", "params": {"x": 1}})
    d["links"].append({"from": "plug.ink", "to": "out.layers"})
    m = EditorModel.open(write_graph(d), recovery_root=tmp_path / "r")
    with pytest.raises(ParamError) as e:
        m.set_param("plug", "x", 2)
    assert str(e.value) == "node 'plug' (FancyPlugin): node type 'FancyPlugin' is not installed; its parameters cannot be edited"
    by_node, _ = m.problems_by_node()
    assert by_node["plug"] == ["unknown node type 'FancyPlugin'"]
    m.set_param("hatch", "spacing", 8.0)
    m.save()
    again = json.loads(m.path.read_text())
    assert {"id": "plug", "type": "FancyPlugin", "params": {"x": 1}} in again["nodes"]
    assert {"from": "plug.ink", "to": "out.layers"} in again["links"]


def test_auto_layout_places_nodes_by_depth():
    g = load_graph(presets_root() / "hatched_brain.json")
    for s in g.nodes.values():
        s.editor = {}
    pos = auto_layout(g)
    assert pos["t1"][0] < pos["iso"][0] < pos["gbuffer"][0] < pos["ssao"][0] < pos["hatch"][0] < pos["composite"][0]
    assert len({tuple(p) for p in pos.values()}) == len(pos)


# ------------------------------------------------------------------------ files
def test_save_writes_the_graph_and_clears_dirty(model):
    model.set_param("hatch", "spacing", 8.0)
    assert model.dirty and model.title.endswith(" *")
    model.save()
    assert not model.dirty
    assert load_graph(model.path).nodes["hatch"].params["spacing"] == 8.0
    model.undo()  # back before the save: unsaved again
    assert model.dirty


def test_failed_save_keeps_the_old_file_and_the_edits(model, monkeypatch):
    old = model.path.read_bytes()
    model.set_param("hatch", "spacing", 8.0)

    def boom(fd):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(os, "fsync", boom)
    with pytest.raises(OSError):
        model.save()
    assert model.path.read_bytes() == old
    assert model.dirty
    assert not [p for p in model.path.parent.iterdir() if p.name.endswith(".part")]


def test_untitled_save_needs_a_name(tmp_path):
    m = EditorModel(recovery_root=tmp_path)
    m.add_node("Composite")
    with pytest.raises(DataError) as e:
        m.save()
    assert str(e.value) == "untitled graph: choose a file name to save it (Save As)"
    m.save(tmp_path / "new.json")
    assert m.path == (tmp_path / "new.json").resolve() and not m.dirty


def test_save_as_elsewhere_keeps_data_paths_pointing_at_the_same_files(model, tmp_path):
    other = tmp_path / "elsewhere" / "deeper"
    other.mkdir(parents=True)
    model.set_param("hatch", "spacing", 8.0)
    model.save(other / "copy.json")
    g = load_graph(other / "copy.json")
    assert g.nodes["vol"].params["path"] == os.path.join("..", "..", "ball.nii.gz")
    assert g.validate() == []
    model.undo()  # the history follows the move too
    assert model.graph.nodes["vol"].params["path"] == os.path.join("..", "..", "ball.nii.gz")


def test_open_refuses_a_broken_file_and_keeps_the_graph(model, tmp_path):
    before = doc(model)
    bad = tmp_path / "bad.json"
    bad.write_text("{ not json")
    with pytest.raises(DataError) as e:
        model.load(bad)
    assert str(e.value) == f"{bad}: line 1 column 3: invalid JSON: Expecting property name enclosed in double quotes"
    assert doc(model) == before


# --------------------------------------------------------------------- recovery
def test_autosave_and_recovery_after_a_crash(model, tmp_path):
    path = model.path
    model.set_param("hatch", "spacing", 11.0)
    model.add_node("SSAO", (10, 400))
    rec = model.autosave()
    assert rec is not None and rec.exists()
    assert model.autosave() is None  # nothing new since
    edited = doc(model)
    del model  # the editor "crashes": no save, no clean quit

    m2 = EditorModel.open(path, recovery_root=tmp_path / "recovery")
    assert m2.pending_recovery is not None
    assert doc(m2)["nodes"][4]["params"]["spacing"] == 6.0  # the file as it was
    m2.recover()
    assert doc(m2) == edited and m2.dirty
    m2.undo()  # the recovery itself is undoable
    assert doc(m2)["nodes"][4]["params"]["spacing"] == 6.0
    m2.redo()
    m2.save()
    assert not rec.exists()  # a complete save removes the recovery file
    m3 = EditorModel.open(path, recovery_root=tmp_path / "recovery")
    assert m3.pending_recovery is None and doc(m3) == edited


def test_declined_recovery_is_deleted(model, tmp_path):
    model.set_param("hatch", "spacing", 11.0)
    rec = model.autosave()
    m2 = EditorModel.open(model.path, recovery_root=tmp_path / "recovery")
    m2.decline_recovery()
    assert not rec.exists()
    assert EditorModel.open(model.path, recovery_root=tmp_path / "recovery").pending_recovery is None


def test_recovery_equal_to_the_file_is_not_offered(model, tmp_path):
    model.set_param("hatch", "spacing", 11.0)
    rec = model.autosave()
    model.undo()
    rec.write_text(rec.read_text())  # an autosave that matches the file again (edits undone before a crash)
    data = json.loads(rec.read_text())
    data["graph"] = doc(model)
    rec.write_text(json.dumps(data))
    assert EditorModel.open(model.path, recovery_root=tmp_path / "recovery").pending_recovery is None
    assert not rec.exists()


def test_undone_edits_remove_the_recovery_file(model):
    model.set_param("hatch", "spacing", 11.0)
    rec = model.autosave()
    model.undo()
    model.autosave()
    assert not rec.exists()


def test_untitled_autosaves_are_offered_at_start(tmp_path):
    m = EditorModel(recovery_root=tmp_path)
    m.add_node("Composite")
    m.autosave()
    m2 = EditorModel(recovery_root=tmp_path)
    found = m2.untitled_recoveries()
    assert len(found) == 1
    m2.pending_recovery = found[0]
    m2.recover()
    assert list(m2.graph.nodes) == ["composite"]
    assert m2.untitled_recoveries() == []  # taken over by this session


def test_models_made_in_one_millisecond_keep_their_own_autosaves(tmp_path):
    models = [EditorModel(recovery_root=tmp_path) for _ in range(20)]   # far faster than 1 ms apart
    assert len({m.recovery_path for m in models}) == 20


def test_corrupt_recovery_file_is_ignored(model, tmp_path):
    model.set_param("hatch", "spacing", 11.0)
    rec = model.autosave()
    rec.write_text('{"inkgraph_recovery": 1, "graph": {"nodes": 3}}')
    assert EditorModel.open(model.path, recovery_root=tmp_path / "recovery").pending_recovery is None


# ---------------------------------------------------------------------- widgets
def test_widgets_follow_the_params_models():
    reg = default_registry()
    kinds = {(t, s.name): s for t, cls in reg.items() for s in widget_specs(cls.Params)}
    spacing = kinds[("HatchLayer", "spacing")]
    assert (spacing.kind, spacing.lo, spacing.hi, spacing.default) == ("slider_float", 1.5, 400.0, 7.0)
    assert kinds[("IsoExtract", "threshold")].kind == "input_float"  # no bounds: a number field
    assert (kinds[("SSAO", "samples")].kind, kinds[("SSAO", "samples")].lo) == ("slider_int", 4.0)
    assert kinds[("SSAO", "denoise")].kind == "checkbox"
    assert kinds[("Composite", "paper")].kind == "color" and kinds[("Composite", "ink")].kind == "color"
    d = kinds[("HatchLayer", "directions")]
    assert (d.kind, d.min_len, d.max_len) == ("vec3_list", 1, 4)
    vol = kinds[("VolumeSource", "path")]
    assert vol.kind == "path" and ".nii.gz" in vol.extensions and ".mgz" in vol.extensions
    assert {".trk", ".tck", ".trx"} <= set(kinds[("StreamlinesSource", "path")].extensions)
    assert ".gii" in kinds[("SurfaceSource", "path")].extensions
    label = kinds[("SurfaceSource", "label")]
    assert (label.kind, label.optional) == ("json", True)


def test_literal_params_get_a_combo():
    from typing import Literal

    from pydantic import Field

    from inkgraph.node import NodeParams

    class P(NodeParams):
        mode: Literal["over", "multiply"] = Field("over", description="Blend mode.")
        centre: tuple[float, float, float] = Field((0.0, 0.0, 0.0), description="A plane point.")

    specs = {s.name: s for s in widget_specs(P)}
    assert (specs["mode"].kind, specs["mode"].choices) == ("combo", ["over", "multiply"])
    assert specs["centre"].kind == "vec3"


def test_text_values():
    assert parse_text_value("") is None
    assert parse_text_value("3") == 3
    assert parse_text_value("[1, 2]") == [1, 2]
    assert parse_text_value("abc") == "abc"
    assert format_text_value(None) == "" and format_text_value([1, 2]) == "[1, 2]"


def test_ending_a_view_gesture_does_not_split_a_slider_drag(model):
    model.set_view(coalesce=True, zoom=1.5)          # a wheel zoom, still open
    model.set_param("hatch", "width", 2.0, coalesce=True)   # a slider drag starts
    model.end_gesture(("view",))                     # the wheel's timer fires mid-drag
    model.set_param("hatch", "width", 3.0, coalesce=True)
    assert [c.label for c in model._undo[-2:]] == ["Change view", "Set hatch.width = 3.0"]
    model.end_gesture()
    model.set_param("hatch", "width", 4.0, coalesce=True)
    assert model._undo[-1].label == "Set hatch.width = 4.0" and model._undo[-2].label == "Set hatch.width = 3.0"
