"""HatchLayer on a flat surface facing the camera: line width and spacing in pixels."""
from __future__ import annotations

import numpy as np
import pytest

from inkgraph import testing
from inkgraph.nodes import GBuffer, HatchLayer

SIZE = (128, 128)


def _hatch(spacing, width, direction=(0.0, 0.0, 1.0), pixel_scale=1.0, zoom=2.0, adapt="continuous", **params):
    mesh = testing.quad(normal=(-1, 0, 0), half=50)
    cam = testing.camera([mesh.bounds], SIZE, {"projection": "orthographic", "zoom": zoom}, pixel_scale)
    gb = testing.run_node(GBuffer(), camera=cam, meshes=[mesh])["gbuffer"]
    node = HatchLayer({"spacing": spacing, "width": width, "directions": [direction], "ao_guided": False, "zoom_adapt": adapt, **params})
    ink = testing.read(testing.run_node(node, camera=cam, gbuffer=gb)["ink"])[..., 0] > 127
    return ink, cam


def _runs(column: np.ndarray) -> tuple[list[int], list[int]]:
    """Lengths and start rows of the inked runs of a column, cut runs at the ends dropped."""
    d = np.diff(np.concatenate([[0], column.astype(int), [0]]))
    starts, ends = np.flatnonzero(d == 1), np.flatnonzero(d == -1)
    keep = (starts > 0) & (ends < len(column))
    return list((ends - starts)[keep]), list(starts[keep])


@pytest.mark.parametrize("spacing,width", [(6.0, 1.0), (8.0, 2.0), (12.0, 3.0), (16.0, 1.5)])
def test_horizontal_lines_have_the_set_width_and_spacing(gl, spacing, width):
    ink, _ = _hatch(spacing, width)
    widths, gaps = [], []
    for x in range(8, SIZE[0] - 8, 5):
        lengths, starts = _runs(ink[:, x])
        widths += lengths
        gaps += list(np.diff(starts))
    assert len(widths) > 20
    assert abs(np.mean(widths) - width) <= 0.5, np.mean(widths)
    assert abs(np.mean(gaps) - spacing) <= 0.5, np.mean(gaps)
    # lines are straight: every column shows the same rows inked
    assert (ink[:, 10] == ink[:, 100]).mean() > 0.97


@pytest.mark.parametrize("angle", [0, 20, 45, 70, 90])
def test_width_does_not_depend_on_the_line_angle(gl, angle):
    """Ink area / line length = width: the coverage is width / spacing at any angle."""
    a = np.radians(angle)
    # in this view the image's up is +z and its right is -y
    direction = (0.0, -np.sin(a), np.cos(a))
    spacing, width = 10.0, 2.0
    ink, _ = _hatch(spacing, width, direction)
    coverage = ink[4:-4, 4:-4].mean()
    assert coverage == pytest.approx(width / spacing, rel=0.12)


def test_marks_scale_with_the_pixel_scale(gl):
    """At supersampling 2 a 1.5 px line is 3 framebuffer pixels wide, spacing 16."""
    ink, cam = _hatch(8.0, 1.5, pixel_scale=2.0)
    lengths, starts = _runs(ink[:, 60])
    assert abs(np.mean(lengths) - 3.0) <= 0.5
    assert abs(np.mean(np.diff(starts)) - 16.0) <= 0.5


def test_nothing_is_inked_off_the_surface(gl):
    mesh = testing.quad(normal=(-1, 0, 0), half=20)
    cam = testing.camera([mesh.bounds], SIZE, {"projection": "orthographic", "zoom": 0.5})
    gb = testing.run_node(GBuffer(), camera=cam, meshes=[mesh])["gbuffer"]
    obj = testing.read(gb.position)[..., 3] > 0
    ink = testing.read(testing.run_node(HatchLayer({"ao_guided": False}), camera=cam, gbuffer=gb)["ink"])[..., 0] > 0
    assert obj.any() and ink.any()
    assert not (ink & ~obj).any()


def test_object_selection(gl):
    a = testing.quad(center=(0, -30, 0), normal=(-1, 0, 0), half=20, object_id=1)
    b = testing.quad(center=(0, 30, 0), normal=(-1, 0, 0), half=20, object_id=2)
    cam = testing.camera([a.bounds, b.bounds], SIZE, {"projection": "orthographic"})
    gb = testing.run_node(GBuffer(), camera=cam, meshes=[a, b])["gbuffer"]
    ids = testing.read(gb.position)[..., 3]
    ink = testing.read(testing.run_node(HatchLayer({"ao_guided": False, "objects": [2]}), camera=cam, gbuffer=gb)["ink"])[..., 0] > 0
    assert ink[ids == 2].mean() > 0.05
    assert not ink[ids == 1].any()


def test_ao_gates_the_layers(gl):
    """Lit regions get no ink; the first layer below `lit`; cross-hatching only further down."""
    mesh = testing.quad(normal=(-1, 0, 0), half=50)
    cam = testing.camera([mesh.bounds], SIZE, {"projection": "orthographic", "zoom": 2.0})
    gb = testing.run_node(GBuffer(), camera=cam, meshes=[mesh])["gbuffer"]
    ao = np.zeros(SIZE[::-1] + (1,), np.uint8)
    levels = [1.0, 0.72, 0.5, 0.72]          # vertical bands of occlusion
    for i, v in enumerate(levels):
        ao[:, i * 32 : (i + 1) * 32] = int(v * 255)
    node = HatchLayer({"spacing": 8, "width": 1.5, "directions": [(0, 0, 1), (0, 1, 0)], "lit": 0.8, "step": 0.15, "dark": 0.0, "zoom_adapt": "continuous"})
    ink = testing.read(testing.run_node(node, camera=cam, gbuffer=gb, ao=testing.texture(ao))["ink"])[..., 0] > 0
    band = [ink[4:-4, i * 32 + 4 : (i + 1) * 32 - 4] for i in range(4)]
    cov = [b.mean() for b in band]
    assert cov[0] == 0
    assert abs(cov[1] * 8 - 1.5) <= 0.5                  # one layer of 1.5 px lines every 8 px
    assert (band[1] == band[1][:, :1]).all()             # ... and only horizontal ones
    assert cov[2] > cov[1] * 1.5                         # cross-hatching below lit - step
    assert not (band[2] == band[2][:, :1]).all()
    assert cov[3] == pytest.approx(cov[1], abs=0.01)


def test_dark_regions_widen_until_black(gl):
    mesh = testing.quad(normal=(-1, 0, 0), half=50)
    cam = testing.camera([mesh.bounds], SIZE, {"projection": "orthographic", "zoom": 2.0})
    gb = testing.run_node(GBuffer(), camera=cam, meshes=[mesh])["gbuffer"]
    covs = []
    for v in (0.6, 0.2, 0.1, 0.0):
        ao = np.full(SIZE[::-1] + (1,), int(v * 255), np.uint8)
        node = HatchLayer({"spacing": 8, "width": 1.5, "directions": [(0, 0, 1)], "dark": 0.3, "dark_gain": 6.0, "zoom_adapt": "continuous"})
        ink = testing.read(testing.run_node(node, camera=cam, gbuffer=gb, ao=testing.texture(ao))["ink"])[..., 0] > 0
        covs.append(ink[4:-4, 4:-4].mean())
    assert covs == sorted(covs)
    assert covs[-1] > 0.95


@pytest.mark.parametrize("zoom", [1.3, 2.0, 2.9, 3.7])
def test_octave_spacing_keeps_the_tone(gl, zoom):
    """With octave adaptation the coverage is width / spacing whatever the zoom."""
    tilt = np.radians(17)  # off the pixel rows, so row quantisation does not bias the count
    ink, _ = _hatch(10.0, 2.0, (0.0, -np.sin(tilt), np.cos(tilt)), zoom=zoom, adapt="octaves")
    assert ink[4:-4, 4:-4].mean() == pytest.approx(0.2, rel=0.1)


def test_octave_lines_stay_put_when_zooming_in(gl):
    """Zooming in adds lines between the old ones; the old ones keep their place."""
    a, cam_a = _hatch(8.0, 1.5, zoom=2.0, adapt="octaves")
    b, cam_b = _hatch(8.0, 1.5, zoom=2.4, adapt="octaves")
    # map each inked row of a (image up = +z) to world z, then to b's rows
    rows_a = np.flatnonzero(a[:, 64])
    z = (63.5 - rows_a) / cam_a.px_per_mm
    rows_b = np.round(63.5 - z * cam_b.px_per_mm).astype(int)
    inside = (rows_b > 2) & (rows_b < 125)
    near = [b[max(r - 1, 0) : r + 2, 64].any() for r in rows_b[inside]]
    assert np.mean(near) > 0.95
    # and there are more lines per millimetre of surface
    per_mm_a = len(_runs(a[:, 64])[0]) / (128 / cam_a.px_per_mm)
    per_mm_b = len(_runs(b[:, 64])[0]) / (128 / cam_b.px_per_mm)
    assert per_mm_b > per_mm_a


@pytest.mark.parametrize("surface", ["folded", "cylinders", "spheres"])
def test_rounded_cutting_surfaces_keep_the_width(gl, surface):
    ink, _ = _hatch(10.0, 2.0, surface=surface, direction=(0.0, 0.6, 0.8))
    cov = ink[4:-4, 4:-4].mean()
    assert cov == pytest.approx(0.2, rel=0.2)
    assert not (ink[:, 20] == ink[:, 100]).all()  # curved, not straight rows


def test_wobble_is_stable_and_moves_lines(gl):
    a, _ = _hatch(10.0, 2.0)
    b, _ = _hatch(10.0, 2.0, wobble=0.3)
    c, _ = _hatch(10.0, 2.0, wobble=0.3)
    assert np.array_equal(b, c)
    assert (a != b).mean() > 0.05
    assert b[4:-4, 4:-4].mean() == pytest.approx(0.2, rel=0.15)
