"""GBuffer's back-face culling: faster, and the same G-buffer wherever it is applied."""
from __future__ import annotations

import numpy as np
import pytest

from inkgraph import testing
from inkgraph.camera import make_camera
from inkgraph.nodes import CuttingPlanes, GBuffer
from inkgraph.ports import MeshData
from inkgraph.view import View

SIZE = (160, 128)
SCENE = [np.array([[-42.0, -42.0, -42.0], [42.0, 42.0, 42.0]])]


def _positions(mesh, view=None, clip=None, cull=True):
    cam = make_camera(View(**(view or {})), SCENE, SIZE)
    gb = testing.run_node(GBuffer({"cull_back_faces": cull}), camera=cam, meshes=[mesh], clip=clip)["gbuffer"]
    return testing.read(gb.position)


def _reversed(mesh: MeshData) -> MeshData:
    tri = mesh.triangles()
    verts = tri[..., :3].reshape(-1, 3)
    faces = np.arange(len(verts)).reshape(-1, 3)[:, ::-1]
    return testing.make_mesh(verts, faces, tri[..., 3:].reshape(-1, 3))


@pytest.mark.parametrize("flip", [False, True])
def test_culling_a_closed_surface_changes_no_pixel(gl, flip):
    sphere = testing.uv_sphere(40.0, rings=32, segments=64)
    if flip:   # the other winding: GL must keep the other side
        sphere = _reversed(sphere)
    assert sphere.winding == (-1 if flip else 1)
    for view in ({}, {"azimuth": 120.0, "elevation": -40.0, "zoom": 1.7}, {"projection": "orthographic"}):
        both = _positions(sphere, view, cull=False)
        culled = _positions(sphere, view)
        assert (both[..., 3] > 0).mean() > 0.1
        np.testing.assert_array_equal(culled, both)
    state = testing.runtime().ctx
    assert state.front_face == "ccw"


def test_no_culling_where_the_inside_shows(gl):
    sphere = testing.uv_sphere(40.0, rings=32, segments=64)
    # a clipped surface is open: its inner walls show through the cut
    cut = CuttingPlanes({"planes": [{"point": (0.0, 0.0, 0.0), "normal": (0.0, -1.0, 0.0)}]}).run(None)["planes"]
    for view in ({"azimuth": 90.0, "elevation": 20.0}, {"azimuth": -90.0, "elevation": 20.0}):   # one looks into the cut
        np.testing.assert_array_equal(_positions(sphere, view, clip=cut), _positions(sphere, view, clip=cut, cull=False))
    # the near plane cuts the sphere when the view centres beyond it: inner walls show
    near_cut = {"center": (0.0, 0.0, 0.0), "azimuth": 0.0, "zoom": 1.0}
    cam = make_camera(View(**near_cut), [np.array([[-15.0, -15.0, -15.0], [15.0, 15.0, 15.0]])], SIZE)
    gb_both = testing.run_node(GBuffer({"cull_back_faces": False}), camera=cam, meshes=[sphere])["gbuffer"]
    gb_cull = testing.run_node(GBuffer({"cull_back_faces": True}), camera=cam, meshes=[sphere])["gbuffer"]
    a, b = testing.read(gb_both.position), testing.read(gb_cull.position)
    assert (a[..., 3] > 0).mean() > 0.3          # the inner wall behind the cut fills much of the frame
    np.testing.assert_array_equal(a, b)


def test_flat_meshes_are_drawn_from_both_sides(gl):
    quad = testing.quad(normal=(1.0, 0.0, 0.0), half=40.0)
    assert quad.winding == 0
    for azimuth in (0.0, 180.0):
        p = _positions(quad, {"azimuth": azimuth})
        assert (p[..., 3] > 0).mean() > 0.2


def test_culling_really_skips_the_far_side(gl):
    """A probe: a sphere whose near half is missing shows its far half's inside unless culled."""
    sphere = testing.uv_sphere(40.0, rings=32, segments=64)
    tri = sphere.triangles()
    cam = make_camera(View(), SCENE, SIZE)
    towards_eye = cam.eye - cam.center
    keep = (tri[..., :3].mean(1) @ towards_eye) < 0          # the far half only
    verts = tri[keep][..., :3].reshape(-1, 3)
    half = testing.make_mesh(verts, np.arange(len(verts)).reshape(-1, 3), tri[keep][..., 3:].reshape(-1, 3))
    half.winding = sphere.winding    # claims to be closed: culling then drops every face seen from inside
    seen = _positions(half, cull=False)[..., 3] > 0
    culled = _positions(half)[..., 3] > 0
    assert seen.mean() > 0.1 and culled.sum() < 0.05 * seen.sum()
