"""The plugin's own test, with inkgraph's offscreen helpers."""
import numpy as np

from inkgraph import testing
from inkgraph.nodes import GBuffer
from inkgraph_outline import Outline


def test_outline_draws_the_silhouette_only():
    sphere = testing.uv_sphere(40.0, rings=48, segments=96)
    cam = testing.camera([sphere.bounds], (96, 96))
    gb = testing.run_node(GBuffer(), camera=cam, meshes=[sphere])["gbuffer"]
    ink = testing.read(testing.run_node(Outline({"width": 2}), camera=cam, gbuffer=gb)["ink"])[..., 0] > 127
    obj = testing.read(gb.position)[..., 3] > 0
    ys, xs = np.nonzero(obj)
    r = np.hypot(ys - ys.mean(), xs - xs.mean())
    radius = np.sqrt(obj.sum() / np.pi)
    inked_r = r[ink[ys, xs]]
    assert ink.sum() > 100
    assert inked_r.min() > radius - 4          # only at the rim: a smooth sphere has no creases
    assert not (ink & ~obj).any()
    testing.release_all()
