"""The port type registry: built-in types, plugin types, refusals, summaries (GL-free)."""
from __future__ import annotations

import types
from dataclasses import dataclass

import numpy as np
import pytest

from inkgraph import GraphError
from inkgraph.node import Input, Node, NodeParams, Output
from inkgraph.porttypes import PIN_SHAPES, PORT_TYPES, PortType, PortTypeRegistry, port_type, port_type_of
from inkgraph.registry import NodeRegistry
from inkgraph.values import PlanesData, StreamlinesData, TextureData, VolumeData


def test_every_builtin_type_declares_what_the_editor_and_batch_need():
    names = {n for n in PORT_TYPES if PORT_TYPES.origin(n) == "inkgraph"}
    assert names == {"Volume", "Mesh", "Streamlines", "GBuffer", "Texture", "Mask", "Image", "Planes", "Strokes"}
    for name in names:
        t = port_type(name)
        assert t.problems() == [], name
        assert t.pin_shape in PIN_SHAPES
    # the editor's colours, one per type, no two alike
    assert len({port_type(n).color for n in names}) == len(names)
    assert [n for n in names if port_type(n).previewable] and not port_type("Mesh").previewable
    assert {n for n in names if port_type(n).crosses_processes} == {"Volume", "Streamlines", "Planes", "Strokes"}


def test_subtypes_fit_supertype_inputs_only():
    assert port_type("Texture").accepts(port_type("Mask"))
    assert port_type("Texture").accepts(port_type("Image"))
    assert not port_type("Mask").accepts(port_type("Texture"))
    assert not port_type("Image").accepts(port_type("Mask"))


def test_summaries_come_from_the_type():
    vol = VolumeData(np.arange(24, dtype=np.float32).reshape(2, 3, 4), np.diag([2.0, 2.0, 3.0, 1.0]))
    assert port_type_of(vol).summary(vol) == "Volume: 2x3x4 voxels of 2x2x3 mm, values 0..23"
    lines = StreamlinesData(np.zeros((5, 3), np.float32), np.array([0, 2]), np.array([2, 3]))
    assert port_type_of(lines).summary(lines) == "Streamlines: 2 streamlines, 5 points"
    planes = PlanesData([(np.zeros(3), np.array([1.0, 0, 0]))])
    assert port_type_of(planes).summary(planes) == "Planes: 1 cutting plane"
    assert port_type("Planes").summary([planes, planes]) == "2 values"
    assert port_type_of(TextureData(None)) is port_type("Texture")


@dataclass
class Contour:
    points: np.ndarray


CONTOUR = PortType("Contour", Contour, "A test polyline.", color=(10, 20, 30), pin_shape="triangle",
                   summarizer=lambda c: f"Contour: {len(c.points)} points", crosses_processes=True)


class MakeContour(Node):
    """Make a contour."""
    outputs = {"contour": Output("Contour")}

    def run(self, ctx):
        return {"contour": Contour(np.zeros((3, 2)))}


class UseContour(Node):
    """Use a contour."""
    inputs = {"contour": Input("Contour")}
    outputs = {"mask": Output("Mask")}

    class Params(NodeParams):
        pass


@pytest.fixture
def contour_type():
    """Leaves the process-wide registry as it found it (the docs list what it holds)."""
    yield CONTOUR
    PORT_TYPES._types.pop("Contour", None)
    PORT_TYPES._origin.pop("Contour", None)


def test_a_module_entry_point_adds_its_port_type_before_its_nodes(contour_type):
    plugin = types.ModuleType("contour_plugin")
    # nodes listed before the type: the type is still registered first
    plugin.__all__ = ["MakeContour", "UseContour", "CONTOUR"]
    plugin.MakeContour, plugin.UseContour, plugin.CONTOUR = MakeContour, UseContour, CONTOUR
    reg = NodeRegistry()
    reg.register_from(plugin, origin="contour = contour_plugin")
    assert "MakeContour" in reg and "UseContour" in reg
    assert port_type("Contour") is CONTOUR
    assert PORT_TYPES.origin("Contour") == "contour = contour_plugin"
    assert port_type("Contour").summary(Contour(np.zeros((4, 2)))) == "Contour: 4 points"
    reg.register_from(plugin, origin="contour = contour_plugin")      # the same declaration again: fine


def test_a_node_with_an_unknown_port_type_is_refused():
    class UsesNothing(Node):
        """Bad."""
        inputs = {"x": Input("Nothing")}

    with pytest.raises(GraphError) as e:
        NodeRegistry().register(UsesNothing)
    assert str(e.value) == "registry: node type 'UsesNothing': input 'x' has unknown port type 'Nothing'"


def test_a_duplicate_or_malformed_port_type_is_refused():
    reg = PortTypeRegistry()
    base = PortType("Thing", Contour, "A thing.")
    reg.register(base, origin="a")
    with pytest.raises(GraphError) as e:
        reg.register(PortType("Thing", Contour, "Another thing."), origin="b")
    assert str(e.value) == "port types: port type 'Thing' from 'b' is already registered by 'a'"
    with pytest.raises(GraphError) as e:
        reg.register(PortType("bad name", Contour, "", color=(300, 0, 0), pin_shape="star"))
    msg = str(e.value)
    assert "port type 'bad name': name 'bad name' is not a PascalCase identifier" in msg
    assert "color (300, 0, 0) is not three integers 0..255" in msg
    assert "pin_shape 'star' is not one of circle, triangle, quad" in msg
    with pytest.raises(GraphError) as e:
        reg.register(PortType("Child", Contour, "", parent=PortType("Orphan", Contour, "")))
    assert "parent 'Orphan' is not a registered port type" in str(e.value)
    with pytest.raises(GraphError, match="port type 'Mesh' has no image preview"):
        port_type("Mesh").preview(None, None)
