"""Composite: depth-sorted and see-through fibers; screen and print styles."""
from __future__ import annotations

import numpy as np

from inkgraph import testing
from inkgraph.nodes import Composite, FiberRender, GBuffer, HatchLayer

from test_fibers import _lines

SIZE = (128, 128)


def _scene():
    sphere = testing.uv_sphere(40.0, rings=48, segments=96)
    t = np.linspace(-20, 20, 21)
    inside = _lines([np.stack([np.zeros_like(t), t, np.zeros_like(t)], 1)])        # within the ball
    outside = _lines([np.stack([np.full_like(t, -60.0), np.zeros_like(t), t + 30], 1)])  # in front of it
    cam = testing.camera([sphere.bounds, np.array([[-60, -40, -40], [40, 40, 50.0]])], SIZE)
    gb = testing.run_node(GBuffer(), camera=cam, meshes=[sphere])["gbuffer"]
    hatch = testing.run_node(HatchLayer({"ao_guided": False, "spacing": 6, "width": 1.5}), camera=cam, gbuffer=gb)["ink"]
    return cam, gb, hatch, inside, outside


def _fibers(cam, streamlines):
    out = testing.run_node(FiberRender({"width": 5, "depth_cue": 0}), camera=cam, streamlines=streamlines)
    return out["fibers"], out["depth"]


def test_a_fiber_inside_a_surface_is_hidden_unless_see_through(gl):
    cam, gb, hatch, inside, _ = _scene()
    fibers, depth = _fibers(cam, inside)
    core = testing.read(fibers)[..., 0] > 127
    assert core.sum() > 50
    sorted_img = testing.read(testing.run_node(Composite({"mode": "depth_sorted"}), camera=cam, layers=[], fibers=fibers, fiber_depth=depth, gbuffer=gb)["image"])
    through = testing.read(testing.run_node(Composite({"mode": "see_through"}), camera=cam, layers=[], fibers=fibers, fiber_depth=depth, gbuffer=gb)["image"])
    assert (sorted_img[core][:, 0] == 255).all()     # nothing of it shows
    assert (through[core][:, 0] == 0).all()          # drawn in black through the surface


def test_a_fiber_in_front_shows_in_depth_sorted_mode(gl):
    cam, gb, hatch, _, outside = _scene()
    fibers, depth = _fibers(cam, outside)
    core = testing.read(fibers)[..., 0] > 127
    img = testing.read(testing.run_node(Composite(), camera=cam, layers=[hatch], fibers=fibers, fiber_depth=depth, gbuffer=gb)["image"])
    assert (img[core][:, 0] == 0).all()
    covered = testing.read(fibers)[..., 1] > 127
    halo = covered & ~core
    assert (img[halo][:, 0] == 255).all()            # the halo clears the hatching behind


def test_print_is_pure_black_and_white_and_screen_grays_the_context(gl):
    cam, gb, hatch, _, outside = _scene()
    fibers, depth = _fibers(cam, outside)
    core = testing.read(fibers)[..., 0] > 127
    ink = testing.read(hatch)[..., 0] > 127
    printed = testing.read(testing.run_node(Composite({"style": "print"}), camera=cam, layers=[hatch], fibers=fibers, fiber_depth=depth, gbuffer=gb)["image"])
    assert set(np.unique(printed[..., :3])) <= {0, 255}
    screen = testing.read(testing.run_node(Composite({"style": "screen", "screen_gray": 0.5}), camera=cam, layers=[hatch], fibers=fibers, fiber_depth=depth, gbuffer=gb)["image"])
    context = ink & ~(testing.read(fibers)[..., 1] > 127)
    assert context.sum() > 100
    assert np.all(np.abs(screen[context][:, 0].astype(int) - 128) <= 1)   # gray marks
    assert (screen[core][:, 0] == 0).all()                                  # black fibers
