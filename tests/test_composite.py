"""Composite: depth-sorted and see-through fibers; screen and print styles."""
from __future__ import annotations

import numpy as np

from inkgraph import testing
from inkgraph.nodes import Composite, FiberRender, GBuffer, HatchLayer

from test_fibers import _lines

SIZE = (128, 128)
HALO_WIDTH = 6.0   # output px: the 5x5 grid 3 px apart, so a 5-px fiber fills 2 of its columns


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


# ------------------------------------------------ the halo stands for visible fibers
# A quad faces the camera (which looks along +x); one fiber runs in front of it, one
# behind it.  A halo that counts every fiber thinned the quad's hatching over the
# hidden one too: a gray ghost with nothing in it after supersampling (fig14).  Fed
# the fibers' depth and the surfaces, the halo counts only the fibers the
# depth-sorted composite shows.
def _quad_and_fibers(size=SIZE, pixel_scale=1.0):
    from inkgraph.nodes import Halo

    quad = testing.quad(center=(0.0, 0.0, 0.0), normal=(-1.0, 0.0, 0.0), half=50.0)
    t = np.linspace(-45, 45, 31)
    front = np.stack([np.full_like(t, -20.0), np.full_like(t, 22.0), t], 1)    # left of centre, in front
    behind = np.stack([np.full_like(t, 20.0), np.full_like(t, -22.0), t], 1)   # right of centre, hidden
    streamlines = _lines([front, behind])
    cam = testing.camera([quad.bounds, streamlines.bounds], size, {"projection": "orthographic"}, pixel_scale)
    gb = testing.run_node(GBuffer(), camera=cam, meshes=[quad])["gbuffer"]
    fibers, depth = _fibers(cam, streamlines)
    halo = Halo({"width": HALO_WIDTH})
    see_through = testing.run_node(halo, camera=cam, fibers=fibers)["halo"]
    depth_sorted = testing.run_node(halo, camera=cam, fibers=fibers, fiber_depth=depth, gbuffer=gb)["halo"]
    return cam, gb, fibers, depth, see_through, depth_sorted


def _hatch(cam, gb, halo=None, **params):
    node = HatchLayer({"ao_guided": False, "spacing": 5, "width": 1.5, "directions": [[0, 0.6, 1]], "halo_thin": 0.9, **params})
    kw = {"halo": halo} if halo is not None else {}
    return testing.run_node(node, camera=cam, gbuffer=gb, **kw)["ink"]


def _near(fibers, which: str, reach: int = 8) -> np.ndarray:
    """Pixels within ``reach`` of the covered pixels of one of the two fibers (left = in front)."""
    from scipy.ndimage import binary_dilation

    covered = testing.read(fibers)[..., 1] > 127
    side = np.zeros_like(covered)
    half = covered.shape[1] // 2
    if which == "front":
        side[:, :half] = covered[:, :half]
    else:
        side[:, half:] = covered[:, half:]
    return binary_dilation(side, iterations=reach) & ~binary_dilation(covered, iterations=1)


def test_the_halo_thins_hatching_only_around_fibers_that_are_seen(gl):
    cam, gb, fibers, depth, see_through, depth_sorted = _quad_and_fibers()
    hidden, seen = _near(fibers, "behind", 4), _near(fibers, "front", 4)
    assert hidden.sum() > 200 and seen.sum() > 200
    plain = testing.read(_hatch(cam, gb))[..., 0]
    old = testing.read(_hatch(cam, gb, see_through))[..., 0]
    new = testing.read(_hatch(cam, gb, depth_sorted))[..., 0]
    assert (plain[hidden] > 127).sum() > 50                       # the quad is hatched over the hidden fiber
    # counting every fiber thins the lines over the hidden one (what fig14 showed) ...
    assert (old[hidden] > 127).sum() < 0.85 * (plain[hidden] > 127).sum()
    # ... counting the visible ones leaves them exactly as without a halo
    assert np.array_equal(new[hidden], plain[hidden])
    assert testing.read(depth_sorted)[..., 0][hidden].max() == 0
    # and a fiber in front still thins the hatching around it, as before
    assert (new[seen] > 127).sum() < 0.85 * (plain[seen] > 127).sum()
    assert np.array_equal(new[seen], old[seen])


def test_no_gray_ghost_over_a_hidden_fiber_in_the_supersampled_figure(gl):
    """At ssaa 2 the thinned lines resolve to gray; over the hidden fiber there is none."""
    from inkgraph.executor import downsample

    cam, gb, fibers, depth, see_through, depth_sorted = _quad_and_fibers((256, 256), pixel_scale=2.0)
    hidden = _near(fibers, "behind", reach=14)[::2, ::2]
    def figure(halo):
        img = testing.read(testing.run_node(Composite(), camera=cam, layers=[_hatch(cam, gb, halo)], fibers=fibers, fiber_depth=depth, gbuffer=gb)["image"])
        return downsample(img, 2)[..., 0]
    plain, old, new = figure(None), figure(see_through), figure(depth_sorted)
    assert np.array_equal(new[hidden], plain[hidden])
    assert np.abs(old[hidden].astype(int) - plain[hidden]).sum() > 20 * 255     # the ghost it was


def test_print_style_near_the_halo_is_pure_black_and_white(gl):
    """Print: the halo makes lines thinner or shorter, never gray (also when it fades them)."""
    cam, gb, fibers, depth, see_through, depth_sorted = _quad_and_fibers()
    seen = _near(fibers, "front", 4)
    hatch = _hatch(cam, gb, depth_sorted, halo_fade=0.4)
    printed = testing.read(testing.run_node(Composite({"style": "print"}), camera=cam, layers=[hatch], fibers=fibers, fiber_depth=depth, gbuffer=gb)["image"])
    assert set(np.unique(printed[seen][:, :3])) == {0, 255}
    plain = testing.read(testing.run_node(Composite({"style": "print"}), camera=cam, layers=[_hatch(cam, gb)])["image"])
    assert 0 < (printed[seen][:, 0] == 0).sum() < 0.85 * (plain[seen][:, 0] == 0).sum()   # thinner, not gray


def test_a_halo_given_depth_without_surfaces_is_one_error(gl):
    import pytest

    from inkgraph.errors import ParamError
    from inkgraph.nodes import Halo

    cam, gb, fibers, depth, _, _ = _quad_and_fibers()
    with pytest.raises(ParamError, match="input 'fiber_depth' is linked but 'gbuffer' is not"):
        testing.run_node(Halo(), camera=cam, fibers=fibers, fiber_depth=depth)


def test_fig14_keeps_its_hatching_where_the_tract_runs_hidden(gl):
    """The preset where the ghost showed: over the tract hidden behind the front face
    the figure is what it is without any halo; around the visible tract it is thinned."""
    from scipy.ndimage import binary_dilation

    import inkgraph
    from inkgraph import Executor, FrameRequest
    from inkgraph.resources import presets_root

    g = inkgraph.load(presets_root() / "fig14_tumour.json")
    ex = Executor(g)
    req = FrameRequest.make(g, size=(312, 296), ssaa=2)
    out = ex.render(req, ["fibers.fibers", "fibers.depth", "gbuffer.gbuffer", "composite.image"])
    covered = testing.read(out["fibers.fibers"])[..., 1] > 127
    surface = testing.read(out["gbuffer.gbuffer"].normal)[..., 3]
    hidden = covered & (surface > 0) & (testing.read(out["fibers.depth"])[..., 0] > surface)
    # the halo's 5x5 grid spans a square of +-width framebuffer pixels
    reach = int(g.nodes["halo"].params["width"] * req.pixel_scale) + 2
    square = np.ones((3, 3), bool)
    seen = covered & ~hidden
    behind = binary_dilation(hidden, square, iterations=reach) & ~binary_dilation(seen, square, iterations=reach)
    front = binary_dilation(seen, square, iterations=reach // 2) & ~covered & (surface > 0)
    haloed = testing.read(out["composite.image"])[..., 0].copy()
    for hatch in ("hatch", "hatch_tumour"):
        g.nodes[hatch].params["halo_thin"] = 0.0
    ex.update(g)
    plain = testing.read(ex.render(req, ["composite.image"])["composite.image"])[..., 0]
    assert (plain[behind] < 128).sum() > 150               # hatching over the hidden tract (about 300 px)
    assert np.array_equal(haloed[behind], plain[behind])   # untouched by the halo: no ghost
    assert (haloed[front] < 128).sum() < (plain[front] < 128).sum() - 20     # thinned beside the visible tract


def test_a_supersampled_print_figure_is_black_and_white_without_a_threshold(gl):
    """Print style holds no gray after the resolve, with or without settings.threshold:
    the lines a halo thins below half an output pixel are shortened, not grayed."""
    import inkgraph
    from inkgraph.resources import presets_root

    g = inkgraph.load(presets_root() / "fig11b_print.json")     # its hatching: halo_thin 0.9
    assert g.nodes["hatch"].params["halo_thin"] == 0.9
    with_threshold = np.asarray(g.render(size=(200, 200), ssaa=2))
    g.set_param("settings.threshold", None)
    img = np.asarray(g.render(size=(200, 200), ssaa=2))
    assert set(np.unique(img[..., :3])) == {0, 255}                 # was 0..255: gray edges and ghosts
    assert np.array_equal(img, with_threshold)                      # the threshold 0.5 had it so
    g.set_param("hatch.halo_thin", 0.0)
    unthinned = np.asarray(g.render(size=(200, 200), ssaa=2))
    assert (img[..., 0] == 0).sum() < (unthinned[..., 0] == 0).sum() - 20   # the halo still takes ink away
