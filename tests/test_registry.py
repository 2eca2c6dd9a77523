"""The node registry: built-ins, duplicates refused, malformed declarations refused."""
from __future__ import annotations

import pytest

from inkgraph import GraphError, Input, Node, NodeParams, NodeRegistry, Output, ParamError, default_registry
from inkgraph.nodes import HatchLayer


def test_builtins_are_registered():
    reg = default_registry()
    for t in ("VolumeSource", "StreamlinesSource", "SurfaceSource", "IsoExtract", "GBuffer", "SSAO", "HatchLayer", "Composite"):
        assert t in reg


def test_duplicate_type_names_are_refused():
    reg = NodeRegistry()
    reg.register(HatchLayer)

    class HatchLayer2(Node):
        type_name = "HatchLayer"

    with pytest.raises(GraphError, match="node type 'HatchLayer' from .* is already registered by"):
        reg.register(HatchLayer2, origin="myplugin")


def test_unknown_port_types_are_refused():
    class Odd(Node):
        inputs = {"x": Input("Hologram")}
        outputs = {"y": Output("Mask")}

    with pytest.raises(GraphError, match="input 'x' has unknown port type 'Hologram'"):
        NodeRegistry().register(Odd)


def test_a_node_runs_alone_with_validated_params():
    n = HatchLayer({"spacing": 9})
    assert n.params.spacing == 9 and n.params.width == 1.25
    # a ParamError naming the node, the parameter and the value, not pydantic's ValidationError
    with pytest.raises(ParamError) as e:
        HatchLayer({"spacing": -1}, "hatch")
    assert str(e.value) == "node 'hatch' (HatchLayer): parameter 'spacing' = -1: Input should be greater than or equal to 1.5"
    with pytest.raises(ParamError, match=r"^node 'HatchLayer' \(HatchLayer\): parameter 'spacng' = 9: Extra inputs are not permitted$"):
        HatchLayer({"spacng": 9})


def test_entry_point_plugins_register_and_broken_ones_warn(monkeypatch):
    import importlib.metadata as md
    import sys
    import types

    import inkgraph.registry as registry

    mod = types.ModuleType("fake_plugin")

    class Outline(Node):
        """Outline a mask."""

        inputs = {"mask": Input("Mask")}
        outputs = {"mask": Output("Mask")}

    mod.Outline = Outline
    mod.__all__ = ["Outline"]
    sys.modules["fake_plugin"] = mod
    eps = [
        md.EntryPoint("outline", "fake_plugin", "inkgraph.nodes"),
        md.EntryPoint("broken", "no_such_module_xyz", "inkgraph.nodes"),
    ]
    monkeypatch.setattr(registry, "entry_points", lambda group: eps if group == "inkgraph.nodes" else [])
    reg = NodeRegistry()
    with pytest.warns(UserWarning, match="plugin 'broken' \\(no_such_module_xyz\\) failed to load"):
        reg.load_entry_points()
    assert "Outline" in reg and reg.origin("Outline") == "outline = fake_plugin"
    del sys.modules["fake_plugin"]
