"""Cutting planes (paper §3.3): clipping in the G-buffer, the plane mask against a CPU
slice of the same volume, the depth test, several planes, contours and compositing."""
from __future__ import annotations

import copy

import numpy as np
import pytest
from scipy.ndimage import map_coordinates

from inkgraph import testing
from inkgraph.graphfile import graph_from_dict
from inkgraph.nodes import Composite, CuttingPlanes, GBuffer, IsoExtract, PlaneMask
from inkgraph.nodes.plane_mask import WHITE, gray_code
from inkgraph.ports import PlanesData, VolumeData

from conftest import ball_graph, sphere_volume

SIZE = (128, 112)
GRAY0, GRAY1 = gray_code(0), gray_code(1)


@pytest.fixture
def volumes():
    """A bright ball (radius 28 mm) and a gray-matter map: a 5 mm rind plus the +y half above z = 12."""
    img = sphere_volume()
    t1 = VolumeData(np.asarray(img.dataobj, np.float32), img.affine, "ball")
    n = t1.array.shape[0]
    ijk = np.mgrid[0:n, 0:n, 0:n].reshape(3, -1).T
    world = (ijk @ img.affine[:3, :3].T + img.affine[:3, 3]).reshape(n, n, n, 3)
    r = np.linalg.norm(world, axis=-1)
    gm = ((r > 23) | ((world[..., 1] > 0) & (world[..., 2] > 12))).astype(np.float32)
    seg = VolumeData(gm, img.affine, "gm")
    yield t1, seg
    t1.release()
    seg.release()


def planes(*pairs) -> PlanesData:
    node = CuttingPlanes({"planes": [{"point": p, "normal": n} for p, n in pairs]})
    return node.run(None)["planes"]


def cam(t1, view=None, size=SIZE):
    return testing.camera([t1.bounds], size, view or {"projection": "orthographic", "zoom": 2.2})


def cpu_labels(camera, planes_data, t1, seg, threshold=50.0, gray_threshold=0.5):
    """The mask a person would draw: per pixel, the nearest plane point not cut away and inside the ball."""
    w, h = camera.size
    inv = np.linalg.inv(camera.view_proj)
    xs = (np.arange(w) + 0.5) / w * 2 - 1
    ys = (np.arange(h) + 0.5) / h * 2 - 1
    X, Y = np.meshgrid(xs, ys)                       # GL rows: bottom first
    def unproject(z):
        c = np.stack([X, Y, np.full_like(X, z), np.ones_like(X)], -1) @ inv.T
        return c[..., :3] / c[..., 3:]
    o, far = unproject(-1.0), unproject(1.0)
    d = far - o
    best = np.full((h, w), np.inf)
    label = np.zeros((h, w), np.uint8)
    eq = planes_data.equations().astype(float)
    for k in range(len(eq)):
        s = (eq[k, 3] - o @ eq[k, :3]) / (d @ eq[k, :3])
        p = o + s[..., None] * d
        ok = (s > 0) & (s < best)
        for j in range(len(eq)):
            if j != k:
                ok &= p @ eq[j, :3] <= eq[j, 3]
        ijk = (p.reshape(-1, 3) - t1.affine[:3, 3]) @ np.linalg.inv(t1.affine[:3, :3]).T
        inside = np.all((ijk >= -0.5) & (ijk <= np.array(t1.array.shape) - 0.5), 1).reshape(h, w)
        v = map_coordinates(t1.array, ijk.T, order=1, mode="nearest").reshape(h, w)
        g = map_coordinates(seg.array, ijk.T, order=1, mode="nearest").reshape(h, w)
        ok &= inside & (v > threshold)
        best = np.where(ok, s, best)
        label = np.where(ok, np.where(g >= gray_threshold, gray_code(k), WHITE), label).astype(np.uint8)
    return label[::-1]                                # top row first, as read back


def gpu_labels(camera, planes_data, t1, seg, gbuffer=None, **params):
    node = PlaneMask({"threshold": 50.0, **params})
    out = testing.run_node(node, camera=camera, planes=planes_data, volume=t1, segmentation=seg, gbuffer=gbuffer)
    return testing.read(out["mask"])[..., 0], out


def test_clip_removes_the_positive_side_of_the_plane(gl):
    mesh = testing.uv_sphere(radius=30, rings=48, segments=96)
    camera = testing.camera([mesh.bounds], SIZE, {"projection": "orthographic", "azimuth": 30, "elevation": 20})
    whole = testing.read(testing.run_node(GBuffer(), camera=camera, meshes=[mesh])["gbuffer"].position)
    cut = testing.read(testing.run_node(GBuffer(), camera=camera, meshes=[mesh], clip=planes(((5, 0, 0), (-1, 0, 0))))["gbuffer"].position)
    seen_whole, seen_cut = whole[..., 3] > 0, cut[..., 3] > 0
    assert (whole[seen_whole, 0] < 0).mean() > 0.3          # unclipped: the near side (x < 0) faces the camera
    assert seen_cut.sum() > 0.3 * seen_whole.sum()
    assert cut[seen_cut, 0].min() >= 5 - 0.05               # nothing of x < 5 survives


def test_mask_agrees_with_a_cpu_slice_of_the_volume(gl, volumes):
    t1, seg = volumes
    p = planes(((3.0, 0.0, 0.0), (-1.0, 0.0, 0.0)))
    camera = cam(t1, {"projection": "orthographic", "zoom": 2.2, "azimuth": 25, "elevation": 10})
    gpu, _ = gpu_labels(camera, p, t1, seg)
    cpu = cpu_labels(camera, p, t1, seg)
    assert (cpu == WHITE).mean() > 0.1 and (cpu == GRAY0).mean() > 0.1 and (cpu == 0).mean() > 0.1
    assert set(np.unique(gpu)) <= {0, WHITE, GRAY0}
    # outside the iso-surface discarded, white kept white, gray where the map says
    assert ((gpu == WHITE) == (cpu == WHITE)).mean() >= 0.98
    assert (gpu == cpu).mean() >= 0.98


def test_label_volumes_take_the_listed_labels(gl, volumes):
    t1, seg = volumes
    labels = VolumeData(np.where(seg.array > 0.5, 3.0, 7.0).astype(np.float32), seg.affine)
    p = planes(((3.0, 0.0, 0.0), (-1.0, 0.0, 0.0)))
    camera = cam(t1)
    as_map, _ = gpu_labels(camera, p, t1, seg)
    as_labels, _ = gpu_labels(camera, p, t1, labels, gray_labels=[3])
    assert (as_map == GRAY0).mean() > 0.1
    assert (as_map == as_labels).mean() > 0.98
    none, _ = gpu_labels(camera, p, t1, labels, gray_labels=[5])
    assert not (none == GRAY0).any() and (none == WHITE).mean() > 0.3
    labels.release()


def test_surfaces_in_front_hide_the_plane_and_clipped_ones_do_not(gl, volumes):
    t1, seg = volumes
    p = planes(((3.0, 0.0, 0.0), (-1.0, 0.0, 0.0)))
    camera = cam(t1)
    mesh = testing.run_node(IsoExtract({"threshold": 50.0, "smooth": 0.0}), volume=t1)["mesh"]
    whole = testing.run_node(GBuffer(), camera=camera, meshes=[mesh])["gbuffer"]
    hidden, _ = gpu_labels(camera, p, t1, seg, gbuffer=whole)
    assert not hidden.any()                                    # the ball's near side is in front of the cut
    clipped = testing.run_node(GBuffer(), camera=camera, meshes=[mesh], clip=p)["gbuffer"]
    shown, _ = gpu_labels(camera, p, t1, seg, gbuffer=clipped)
    cpu = cpu_labels(camera, p, t1, seg)
    assert (shown == cpu).mean() >= 0.98


def test_each_plane_has_its_own_gray_id_and_planes_cut_each_other(gl, volumes):
    t1, seg = volumes
    p = planes(((0.0, 0.0, 0.0), (-1.0, 0.0, 0.0)), ((0.0, 0.0, 4.0), (0.0, 0.0, 1.0)))
    camera = cam(t1, {"projection": "orthographic", "zoom": 2.2, "azimuth": 30, "elevation": 35})
    gpu, _ = gpu_labels(camera, p, t1, seg)
    cpu = cpu_labels(camera, p, t1, seg)
    assert (cpu == GRAY0).mean() > 0.02 and (cpu == GRAY1).mean() > 0.02
    assert set(np.unique(gpu)) == {0, WHITE, GRAY0, GRAY1}
    assert (gpu == cpu).mean() >= 0.98


def test_contour_follows_the_gray_white_boundary(gl, volumes):
    t1, seg = volumes
    p = planes(((3.0, 0.0, 0.0), (-1.0, 0.0, 0.0)))
    camera = cam(t1)
    labels, out = gpu_labels(camera, p, t1, seg, contour_width=2.0)
    ink = testing.read(out["contour"])[..., 0] > 127
    white, gray = labels == WHITE, labels == GRAY0
    boundary = white & (np.roll(gray, 1, 0) | np.roll(gray, -1, 0) | np.roll(gray, 1, 1) | np.roll(gray, -1, 1))
    assert boundary.sum() > 30
    assert ink[boundary].mean() > 0.9                          # the line is there ...
    from scipy.ndimage import binary_dilation

    near = binary_dilation(boundary, iterations=2)
    assert ink[~near].sum() == 0                               # ... and nowhere else
    assert 0.5 * boundary.sum() < ink.sum() < 4 * boundary.sum()
    _, plain = gpu_labels(camera, p, t1, seg)
    assert not testing.read(plain["contour"]).any()            # off by default


def test_outline_runs_inside_the_cut_face(gl, volumes):
    t1, seg = volumes
    p = planes(((3.0, 0.0, 0.0), (-1.0, 0.0, 0.0)))
    labels, out = gpu_labels(cam(t1), p, t1, seg, outline_width=1.5)
    ink = testing.read(out["contour"])[..., 0] > 127
    assert ink.sum() > 50
    assert not ink[labels == 0].any()
    edge = (labels > 0) & ((np.roll(labels, 1, 0) == 0) | (np.roll(labels, -1, 1) == 0))
    assert ink[edge].mean() > 0.9


def test_composite_paints_cut_faces_white_over_hatching_then_the_cut_ink(gl):
    h, w = 40, 60
    hatch = np.full((h, w), 255, np.uint8)
    mask = np.zeros((h, w), np.uint8)
    mask[:, 20:40] = WHITE
    mask[:, 40:] = GRAY0
    stipples = np.zeros((h, w), np.uint8)
    stipples[10:13, 45:48] = 255
    camera = testing.camera([np.array([[-1.0, -1, -1], [1, 1, 1]])], (w, h))
    img = testing.read(testing.run_node(
        Composite(), camera=camera, layers=[testing.texture(hatch, "ink")],
        cut=testing.texture(mask), cut_ink=[testing.texture(stipples, "ink")],
    )["image"])[..., 0]
    assert (img[:, :20] == 0).all()               # hatching where nothing is cut
    assert (img[:, 20:40] == 255).all()            # white matter stays white
    assert (img[10:13, 45:48] == 0).all()          # stipples on the gray matter
    assert (img[20:, 40:] == 255).all()
    plain = testing.read(testing.run_node(Composite(), camera=camera, layers=[testing.texture(hatch, "ink")])["image"])[..., 0]
    assert (plain == 0).all()                      # unchanged without the new inputs


def _planes_doc(planes_param):
    doc = copy.deepcopy(ball_graph())
    doc["nodes"].append({"id": "cuts", "type": "CuttingPlanes", "params": {"planes": planes_param}})
    doc["links"].append({"from": "cuts.planes", "to": "gb.clip"})
    return doc


def test_plane_parameters_are_validated():
    def problems(p):
        return [str(x) for x in graph_from_dict(_planes_doc(p)).validate(check_data=False)]

    assert problems([{"point": [0, 0, 0], "normal": [1, 0, 0]}]) == []
    zero = problems([{"point": [0, 0, 0], "normal": [0, 0, 0]}])
    assert len(zero) == 1 and "node 'cuts'" in zero[0] and "normal (0.0, 0.0, 0.0) is not a direction" in zero[0]
    many = problems([{"point": [0, 0, 0], "normal": [1, 0, 0]}] * 7)
    assert len(many) == 1 and "node 'cuts'" in many[0] and "planes" in many[0]
    assert problems([]) and "planes" in problems([])[0]


def test_the_preset_shows_a_cut_brain_with_stippled_gray_matter(gl):
    import inkgraph
    from conftest import REPO

    g = inkgraph.load(REPO / "graphs" / "fig07_stipple_gray_matter.json")
    size = (234, 222)                                          # a quarter of its own size, its own ssaa
    img = g.render(size=size)[..., 0]
    mask = g.render(size=size, output="cut.mask")[..., 0]      # labels shown as gray values
    stipples = g.render(size=size, output="stipple.ink")[..., 0] < 128
    hatching = g.render(size=size, output="hatch.ink")[..., 0] < 128
    white, gray = mask == WHITE, np.abs(mask.astype(int) - GRAY0) <= 2
    assert white.mean() > 0.05 and gray.mean() > 0.05         # the cut shows white and gray matter
    assert stipples[gray].mean() > 0.05 and not stipples[mask == 0].any()
    assert hatching.mean() > 0.01
    assert (img[white] > 200).mean() > 0.95                    # white matter stays white in the figure
    assert (img[gray] < 128).mean() > 0.05                     # stipples in the gray matter
    again = inkgraph.load(REPO / "graphs" / "fig07_stipple_gray_matter.json").render(size=size)[..., 0]
    assert np.array_equal(img, again)                          # the same graph and view, the same figure


def test_smoothing_tests_the_volume_as_iso_extract_sees_it(gl, volumes):
    from scipy.ndimage import gaussian_filter

    t1, seg = volumes
    bumpy = VolumeData(t1.array * (1 + 0.6 * np.sin(np.arange(t1.array.shape[1]) * 1.7))[None, :, None], t1.affine)
    p = planes(((3.0, 0.0, 0.0), (-1.0, 0.0, 0.0)))
    camera = cam(t1)
    smooth = VolumeData(gaussian_filter(bumpy.array, 1.5, mode="nearest"), t1.affine)
    gpu, _ = gpu_labels(camera, p, bumpy, seg, smooth=1.5)
    assert (gpu == cpu_labels(camera, p, smooth, seg)).mean() >= 0.98
    assert (gpu != cpu_labels(camera, p, bumpy, seg)).mean() > 0.02      # it did smooth
    for v in (bumpy, smooth):
        v.release()



@pytest.mark.parametrize("normal", [(1.0, 0.0, 0.0), (0.3, 0.8, 0.5), (0.0, -0.6, 0.8)])
def test_the_drawn_section_holds_every_point_above_the_threshold(volumes, normal):
    """PlaneMask rasterises one convex polygon per plane: no point of the plane whose
    trilinear value exceeds the threshold may lie outside it (it would never be drawn),
    and it hugs the ball's section rather than the grid's."""
    from inkgraph.nodes.plane_mask import _plane_basis, _section_outline

    t1, _ = volumes
    n = np.asarray(normal) / np.linalg.norm(normal)
    point = np.array([4.0, -3.0, 2.0])
    ring = _section_outline(t1, 50.0, point, n)
    u, v = _plane_basis(n)
    ring2 = np.column_stack([(ring - point) @ u, (ring - point) @ v])
    # dense samples of the plane over the grid, 0.25 mm apart
    s = np.arange(-45.0, 45.0, 0.25)
    U, V = np.meshgrid(s, s)
    world = point + U[..., None] * u + V[..., None] * v
    ijk = (world.reshape(-1, 3) - t1.affine[:3, 3]) @ np.linalg.inv(t1.affine[:3, :3]).T
    shape = np.array(t1.array.shape)
    in_grid = np.all((ijk >= -0.5) & (ijk <= shape - 0.5), 1)
    value = map_coordinates(t1.array, np.clip(ijk, 0, shape - 1).T, order=1, mode="nearest")
    above = in_grid & (value > 50.0)
    assert above.sum() > 1000
    pts = np.column_stack([U.ravel(), V.ravel()])
    edge = np.roll(ring2, -1, axis=0) - ring2
    cross = edge[None, :, 0] * (pts[:, None, 1] - ring2[None, :, 1]) - edge[None, :, 1] * (pts[:, None, 0] - ring2[None, :, 0])
    inside = (cross >= -1e-9).all(1)
    assert inside[above].all()
    # the polygon's area: the section's (a disc) plus a margin of about two voxel diagonals
    area = 0.5 * abs(np.sum(ring2[:, 0] * np.roll(ring2[:, 1], -1) - np.roll(ring2[:, 0], -1) * ring2[:, 1]))
    section = above.sum() * 0.25**2
    assert section < area < 2.0 * section
    assert _section_outline(t1, 1000.0, point, n) is None       # nothing that high
