"""Screen regions: the pixels a G-buffer's surfaces can cover, and the passes shaded there alone.

SSAO, HatchLayer and Composite shade only the surfaces' region (a scissor) and clear the
rest, which must change no pixel of their results.
"""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from inkgraph import testing
from inkgraph.camera import make_camera
from inkgraph.meshes import hull_points
from inkgraph.nodes import SSAO, Composite, GBuffer, HatchLayer
from inkgraph.ports import resize_region, union_regions
from inkgraph.view import View

SIZE = (160, 128)
SCENE = [np.array([[-100.0, -100.0, -100.0], [100.0, 100.0, 100.0]])]


def _region_mask(region, size):
    """(H, W) bool, top row first, of a GL-convention region."""
    w, h = size
    m = np.zeros((h, w), bool)
    x0, y0, x1, y1 = region
    m[h - y1 : h - y0, x0:x1] = True
    return m


def _gbuffer(mesh, view=None, size=SIZE, tile=None):
    cam = make_camera(View(**(view or {})), SCENE, size, tile=tile)
    return testing.run_node(GBuffer(), camera=cam, meshes=[mesh])["gbuffer"], cam


@pytest.mark.parametrize(
    "view, tile",
    [
        ({}, None),
        ({"azimuth": 70.0, "elevation": -30.0, "zoom": 2.5}, None),   # partly off the frame
        ({"projection": "orthographic", "azimuth": 200.0}, None),
        ({"zoom": 1.5}, (40, 20, 80, 64)),                           # one tile of a tiled render
    ],
)
def test_region_holds_every_covered_pixel_and_little_else(gl, view, tile):
    sphere = testing.uv_sphere(30.0, center=(25.0, -20.0, 10.0), rings=24, segments=48)
    gb, cam = _gbuffer(sphere, view, tile=tile)
    covered = testing.read(gb.position)[..., 3] > 0
    assert covered.any()
    inside = _region_mask(gb.region, cam.size)
    assert not (covered & ~inside).any()
    # the hull's box: at most two pixels of slack each side of the covered pixels' box
    ys, xs = np.nonzero(covered)
    h = cam.size[1]
    x0, y0, x1, y1 = gb.region
    assert x0 >= xs.min() - 2 and x1 <= xs.max() + 3
    assert y0 >= h - 1 - ys.max() - 2 and y1 <= h - ys.min() + 2


def test_a_mesh_off_the_frame_or_empty_has_an_empty_region(gl):
    far_off = testing.uv_sphere(10.0, center=(0.0, 400.0, 0.0), rings=8, segments=16)
    gb, _ = _gbuffer(far_off)
    assert gb.region == (0, 0, 0, 0)
    empty = testing.make_mesh(np.zeros((0, 3)), np.zeros((0, 3), np.int64))
    gb, _ = _gbuffer(empty)
    assert gb.region == (0, 0, 0, 0)
    ao = testing.read(testing.run_node(SSAO({}), camera=gb.camera, gbuffer=gb)["ao"])
    assert (ao == 255).all()


def test_points_behind_the_eye_give_the_whole_frame(gl):
    cam = make_camera(View(), SCENE, SIZE)
    behind = cam.eye + 50.0 * (cam.eye - cam.center) / np.linalg.norm(cam.eye - cam.center)
    assert cam.screen_region(np.array([cam.center, behind])) is None
    assert cam.screen_region(np.array([cam.center])) is not None
    assert cam.screen_region(np.array([cam.center, [np.inf, 0.0, 0.0]])) is None
    assert cam.screen_region(np.array([cam.center, [np.nan, 0.0, 0.0]])) is None


def test_hull_points_are_mesh_vertices_and_flat_meshes_fall_back_to_bounds(gl):
    sphere = testing.uv_sphere(20.0, rings=16, segments=32)
    v = sphere.triangles()[..., :3].reshape(-1, 3)
    assert len(sphere.hull) < len(np.unique(v, axis=0))
    nearest = np.linalg.norm(sphere.hull[:, None] - v[None], axis=-1).min(1)
    assert nearest.max() < 1e-4
    assert np.allclose(sphere.hull.min(0), v.min(0), atol=1e-4) and np.allclose(sphere.hull.max(0), v.max(0), atol=1e-4)
    flat = testing.quad()
    assert flat.hull is None
    corners = flat.outline_points()
    assert corners.shape == (8, 3)
    assert np.allclose(corners.min(0), flat.bounds[0]) and np.allclose(corners.max(0), flat.bounds[1])
    assert hull_points(np.zeros((3, 3))) is None


def test_region_arithmetic():
    assert union_regions([(2, 3, 10, 12), (0, 5, 4, 20), (0, 0, 0, 0)], (16, 16)) == (0, 3, 10, 16)
    assert union_regions([(2, 3, 10, 12), None], (16, 16)) is None
    assert union_regions([], (16, 16)) == (0, 0, 0, 0)
    # half resolution: whole pixels of the smaller frame, one of slack
    assert resize_region((10, 20, 31, 41), (100, 80), (50, 40)) == (4, 9, 17, 22)
    assert resize_region((10, 20, 31, 41), (100, 80), (100, 80)) == (10, 20, 31, 41)
    assert resize_region(None, (100, 80), (50, 40)) is None


@pytest.mark.parametrize("half, denoise", [(False, True), (True, True), (True, False)])
def test_shading_the_region_alone_changes_no_pixel(gl, half, denoise):
    """SSAO, HatchLayer and Composite give the same images with the region as without it."""
    sphere = testing.uv_sphere(30.0, center=(25.0, -20.0, 10.0), rings=24, segments=48)
    box = testing.uv_sphere(12.0, center=(-30.0, 25.0, 0.0), rings=12, segments=24, object_id=2)
    cam = make_camera(View(azimuth=30.0, elevation=10.0, zoom=1.2), SCENE, SIZE)
    gb = testing.run_node(GBuffer(), camera=cam, meshes=[sphere, box])["gbuffer"]
    x0, y0, x1, y1 = gb.region
    assert (x1 - x0) * (y1 - y0) < 0.8 * SIZE[0] * SIZE[1]
    images = []
    for g in (gb, dataclasses.replace(gb, region=None)):
        ao = testing.run_node(SSAO({"radius": 8.0, "half_resolution": half, "denoise": denoise}), camera=cam, gbuffer=g)["ao"]
        hatch = HatchLayer({"spacing": 5.0, "width": 1.5, "lit": 0.99, "directions": [(0, 0, 1), (1, 1, 0)]})
        ink = testing.run_node(hatch, camera=cam, gbuffer=g, ao=ao)["ink"]
        image = testing.run_node(Composite({"paper": (1.0, 0.95, 0.9)}), camera=cam, layers=[ink])["image"]
        images.append([testing.read(t) for t in (ao, ink, image)])
        assert (ao.region is None) == (g.region is None) and (image.region is None)
    (ao_r, ink_r, img_r), (ao_f, ink_f, img_f) = images
    assert (ink_f > 127).sum() > 100 and (ao_f < 200).sum() > 20   # hatched, partly occluded
    np.testing.assert_array_equal(ao_r, ao_f)
    np.testing.assert_array_equal(ink_r, ink_f)
    np.testing.assert_array_equal(img_r, img_f)


def test_composite_with_a_layer_without_region_shades_every_pixel(gl):
    cam = make_camera(View(), SCENE, SIZE)
    a = np.zeros((SIZE[1], SIZE[0]), np.uint8)
    a[5:9, 3:7] = 255   # ink outside the other layer's region
    plain = testing.texture(a)
    sphere = testing.uv_sphere(10.0, rings=8, segments=16)
    gb = testing.run_node(GBuffer(), camera=cam, meshes=[sphere])["gbuffer"]
    ink = testing.run_node(HatchLayer({"ao_guided": False}), camera=cam, gbuffer=gb)["ink"]
    img = testing.read(testing.run_node(Composite({}), camera=cam, layers=[ink, plain])["image"])
    assert (img[5:9, 3:7, :3] == 0).all()
    assert (img[20:, :, :3][~(testing.read(ink)[20:, :, 0] > 0)] == 255).all()


def test_scissored_draw_leaves_no_scissor_behind(gl):
    tex = gl.ctx.texture((32, 32), 1, dtype="f1")
    try:
        prog = gl.program("composite", {"LAYERS": 0})
        fbo = gl.ctx.framebuffer(color_attachments=[tex])
        fbo.use()
        fbo.clear(0.0, 0.0, 0.0, 1.0)
        prog["u_paper"].value = (1.0, 1.0, 1.0)
        gl.draw_fullscreen(prog, (4, 8, 12, 20))
        a = np.frombuffer(tex.read(), np.uint8).reshape(32, 32)   # bottom row first
        assert (a[8:20, 4:12] == 255).all() and a.sum() == 255 * 8 * 12
        gl.draw_fullscreen(prog, (0, 0, 0, 0))   # an empty region draws nothing
        assert np.frombuffer(tex.read(), np.uint8).sum() == 255 * 8 * 12
        gl.draw_fullscreen(prog)
        assert (np.frombuffer(tex.read(), np.uint8) == 255).all()
        gl.bind_default()
        fbo.release()
    finally:
        tex.release()


def _strip(x):
    return dataclasses.replace(x, region=None)


def _in_situ(t1, seg, strip: bool) -> dict:
    """fig01's chain on a ball: clipped surface, SSAO, hatching thinned by a halo, the cut
    with stipples, contour and outline, fibers; ``strip``: every region dropped on the way."""
    from inkgraph.nodes import CuttingPlanes, FiberRender, Halo, PlaneMask, Stipple

    s = _strip if strip else (lambda x: x)
    sphere = testing.uv_sphere(27.0, rings=32, segments=64)
    planes = CuttingPlanes({"planes": [{"point": (4.0, 0.0, 0.0), "normal": (-1.0, 0.0, 0.0)}]}).run(None)["planes"]
    t = np.linspace(-15, 15, 16)
    lines = testing.make_streamlines([np.stack([t * 0.2 + 8, t, 0.5 * t], 1), np.stack([t, 0 * t + 5, 0 * t - 20], 1)])
    cam = make_camera(View(azimuth=-40.0, elevation=15.0, zoom=1.6), [t1.bounds], SIZE)
    gb = s(testing.run_node(GBuffer(), camera=cam, meshes=[sphere], clip=planes)["gbuffer"])
    ao = s(testing.run_node(SSAO({"radius": 6.0, "half_resolution": True}), camera=cam, gbuffer=gb)["ao"])
    fib = testing.run_node(FiberRender({"width": 5.0}), camera=cam, streamlines=lines)
    fibers, depth = s(fib["fibers"]), s(fib["depth"])
    halo = s(testing.run_node(Halo({"width": 10.0}), camera=cam, fibers=fibers)["halo"])
    ink = s(testing.run_node(HatchLayer({"spacing": 5.0, "width": 1.5, "lit": 0.99}), camera=cam, gbuffer=gb, ao=ao, halo=halo)["ink"])
    pm = testing.run_node(PlaneMask({"threshold": 50.0, "contour_width": 1.5, "outline_width": 1.0}), camera=cam,
                          planes=planes, volume=t1, segmentation=seg, gbuffer=gb)
    mask, contour = s(pm["mask"]), s(pm["contour"])
    dots = s(testing.run_node(Stipple({"tone": 0.3}), camera=cam, planes=planes, mask=mask)["ink"])
    image = testing.run_node(Composite({"style": "screen"}), camera=cam, layers=[ink], cut=mask, cut_ink=[dots, contour],
                             fibers=fibers, fiber_depth=depth, gbuffer=gb)["image"]
    parts = {"ao": ao, "fibers": fibers, "depth": depth, "halo": halo, "ink": ink, "mask": mask, "contour": contour, "dots": dots, "image": image}
    return {k: (v, testing.read(v)) for k, v in parts.items()}


def test_the_whole_in_situ_chain_is_unchanged_by_regions(gl):
    from conftest import sphere_volume
    from inkgraph.ports import VolumeData

    img = sphere_volume()
    t1 = VolumeData(np.asarray(img.dataobj, np.float32), img.affine, "ball")
    seg = VolumeData((t1.array > 50).astype(np.float32) * (np.arange(t1.array.shape[2]) > 20)[None, None, :], img.affine, "gm")
    try:
        with_regions, without = _in_situ(t1, seg, strip=False), _in_situ(t1, seg, strip=True)
    finally:
        t1.release()
        seg.release()
    for name, (tex, a) in with_regions.items():
        np.testing.assert_array_equal(a, without[name][1], err_msg=name)
        if tex.region is not None:
            # everything but background lies inside the region, which is not the whole frame
            background = a[0, 0] if name != "ao" else 255
            marked = (a != background).any(-1)
            assert marked.any(), name
            assert not (marked & ~_region_mask(tex.region, tex.size)).any(), name
            x0, y0, x1, y1 = tex.region
            assert (x1 - x0) * (y1 - y0) < 0.9 * tex.size[0] * tex.size[1], name
    assert {n for n, (t, _) in with_regions.items() if t.region is None} == {"image"}


def test_reading_back_a_region(gl):
    a = (np.arange(40 * 30) % 251).astype(np.uint8).reshape(30, 40)   # top row first
    tex = testing.texture(a).texture
    whole = gl.read_texture(tex)[..., 0]
    np.testing.assert_array_equal(whole, a)
    part = gl.read_texture(tex, (5, 3, 17, 11))[..., 0]               # GL: x 5..16, rows 3..10 from the bottom
    np.testing.assert_array_equal(part, a[30 - 11 : 30 - 3, 5:17])
    assert gl.read_texture(tex, (5, 3, 5, 11)).shape == (8, 0, 1)


def test_a_layer_for_some_objects_shades_their_region_alone(gl):
    big = testing.uv_sphere(30.0, center=(25.0, -20.0, 10.0), rings=24, segments=48)
    small = testing.uv_sphere(10.0, center=(-40.0, 30.0, 0.0), rings=12, segments=24, object_id=2)
    cam = make_camera(View(azimuth=30.0, elevation=10.0), SCENE, SIZE)
    gb = testing.run_node(GBuffer(), camera=cam, meshes=[big, small])["gbuffer"]
    assert set(gb.object_regions) == {1, 2}
    assert gb.region_of([2]) == gb.object_regions[2] and gb.region_of([]) == gb.region
    assert gb.region_of([7]) == (0, 0, 0, 0)          # an object not drawn covers nothing
    r1, r2 = gb.object_regions[1], gb.object_regions[2]
    assert (r2[2] - r2[0]) * (r2[3] - r2[1]) < 0.3 * (r1[2] - r1[0]) * (r1[3] - r1[1])
    node = HatchLayer({"spacing": 4.0, "width": 1.5, "ao_guided": False, "objects": [2]})
    ink = testing.run_node(node, camera=cam, gbuffer=gb)["ink"]
    full = testing.run_node(node, camera=cam, gbuffer=dataclasses.replace(gb, region=None))["ink"]
    assert ink.region == r2
    a = testing.read(ink)
    np.testing.assert_array_equal(a, testing.read(full))
    ids = testing.read(gb.position)[..., 3]
    assert (a[..., 0] > 127).sum() > 20 and not ((a[..., 0] > 0) & (ids != 2)).any()
