"""The plugin's own tests: the port type is registered, and the dots land where the points project."""
import numpy as np

from inkgraph import testing
from inkgraph.ports import port_type
from inkgraph_landmarks import LANDMARKS, LandmarkDots, LandmarkSet, LandmarkSource


def test_the_port_type_is_registered_with_its_editor_look():
    from inkgraph.registry import default_registry

    assert "LandmarkDots" in default_registry()          # loading the plugins registers the type
    t = port_type("Landmarks")
    assert t is LANDMARKS and t.color == (240, 96, 96) and t.pin_shape == "triangle"
    assert t.summary(LandmarkSet(np.zeros((3, 3)))) == "Landmarks: 3 points"
    assert t.crosses_processes and not t.previewable


def test_source_passes_its_points_on():
    out = testing.run_node(LandmarkSource({"points": [[1, 2, 3], [4, 5, 6]], "names": ["a", "b"]}), camera=None)
    assert out["landmarks"].points.tolist() == [[1, 2, 3], [4, 5, 6]] and out["landmarks"].names == ["a", "b"]


def test_a_dot_is_inked_at_the_projected_centre_with_the_given_diameter():
    sphere = testing.uv_sphere(40.0)
    cam = testing.camera([sphere.bounds], (96, 96))
    points = LandmarkSet(np.array([cam.center]))
    ink = testing.read(testing.run_node(LandmarkDots({"size": 9}), camera=cam, landmarks=points)["ink"])[..., 0] > 127
    ys, xs = np.nonzero(ink)
    assert abs(xs.mean() - 47.5) < 1 and abs(ys.mean() - 47.5) < 1     # the scene centre projects to mid-frame
    assert xs.max() - xs.min() + 1 in (8, 9, 10)                       # 9 output pixels across
    assert abs(ink.sum() - np.pi * 4.5 ** 2) < 12
    testing.release_all()
