"""VTK rendering the same scene as an inkgraph graph: the usual route, timed.

    python benchmarks/vtk_compare.py [GRAPH] [--frames 20] [--size 935x888]
        [--scenes a,b,c] [--tube-radius 0.5] [--peeling 0] [--ssao-radius 4]
        [--ssao-kernel 256] [--xvfb 0] [--save DIR]

Needs VTK (``pip install -e .[bench]``).  The graph (default: the fig01 preset if
present, else fig10, else hatched_brain) gives the iso-surface (its IsoExtract
threshold and smoothing, extracted with inkgraph's own marching cubes, so the
triangles are the same), the streamlines (its StreamlinesSource, or the bundled
750), the view and the frame size.  Two scenes, each rendered offscreen:

``a``  the opaque surface plus the fibers as 1-pixel polylines;
``b``  the surface at opacity 0.3 plus the fibers as tubes (vtkTubeFilter, 8
       sides, radius 0.5 mm), translucency by VTK's default order-independent
       transparency; ``--peeling 1`` uses depth peeling instead (about ten times
       slower on llvmpipe for no visible gain on this scene);
``c``  the illustrative route a PyVista/VTK user builds (what PyVista's
       ``enable_ssao``, ``add_silhouette``, black tubes and
       ``enable_anti_aliasing('ssaa')`` assemble): the opaque surface with
       screen-space ambient occlusion (``vtkSSAOPass``, ``--ssao-kernel`` 256
       samples as PyVista's default, ``--ssao-radius`` 4 mm, blurred), its
       silhouette edges recomputed for each camera (``vtkPolyDataSilhouette``,
       black 2-pixel lines), the fibers as black tubes (as ``b``), the whole frame
       supersampled by ``vtkSSAAPass``.

Each frame advances the camera's azimuth by 360/FRAMES degrees about the scene's
centre with inkgraph's camera (same eye, focal point, view-up, vertical view angle
and clipping range); after 2 warm-up frames it times ``Render()`` plus reading the
RGBA pixels back (which waits for the renderer).  One JSON line per scene.
Offscreen through EGL where the VTK wheel has it, otherwise under an Xvfb that the
script starts on a free display and stops at the end.
"""
from __future__ import annotations

import atexit
import os
import platform
import shutil
import statistics
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import arg, emit  # noqa: E402
from _scene import default_graph, iso_mesh, orbit_view, scene_of, streamlines_of, vtk_camera_of  # noqa: E402

WARMUP = 2


# ---------------------------------------------------------------------- windows
def _start_xvfb() -> subprocess.Popen:
    """Start Xvfb on the first free display from :90 and point DISPLAY at it."""
    exe = shutil.which("Xvfb")
    if exe is None:
        raise RuntimeError("VTK has no offscreen (EGL/OSMesa) window here and Xvfb is not installed")
    for n in range(90, 200):
        if Path(f"/tmp/.X{n}-lock").exists() or Path(f"/tmp/.X11-unix/X{n}").exists():
            continue
        proc = subprocess.Popen([exe, f":{n}", "-screen", "0", "1920x1200x24", "-nolisten", "tcp"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        for _ in range(100):
            if Path(f"/tmp/.X11-unix/X{n}").exists():
                break
            if proc.poll() is not None:
                break
            time.sleep(0.05)
        if proc.poll() is None:
            os.environ["DISPLAY"] = f":{n}"
            os.environ.pop("VTK_DEFAULT_OPENGL_WINDOW", None)

            def stop():
                proc.terminate()
                try:
                    proc.wait(5)
                except subprocess.TimeoutExpired:
                    proc.kill()

            atexit.register(stop)
            return proc
    raise RuntimeError("no free X display number between :90 and :199 for Xvfb")


def _gl_info(rw) -> dict:
    caps = rw.ReportCapabilities() or ""
    info = {}
    for line in caps.splitlines():
        for key, name in (("OpenGL renderer string:", "gl_renderer"), ("OpenGL version string:", "gl_version")):
            if line.startswith(key):
                info[name] = line[len(key):].strip()
    return info


def _window(size: tuple[int, int]):
    import vtk

    rw = vtk.vtkRenderWindow()
    rw.SetOffScreenRendering(1)
    rw.SetSize(*size)
    rw.SetMultiSamples(0)
    return rw


def offscreen_backend(force_xvfb: bool = False) -> str:
    """Make VTK's next windows render offscreen; return ``'egl'``, ``'osmesa'``, ``'x'`` or ``'xvfb'``."""
    if force_xvfb:
        _start_xvfb()
        return "xvfb"
    if os.environ.get("DISPLAY"):
        return "x"
    # headless: ask for EGL (the PyPI wheels carry it) rather than probing X first
    os.environ.setdefault("VTK_DEFAULT_OPENGL_WINDOW", "vtkEGLRenderWindow")
    try:
        import vtk

        rw = _window((8, 8))
        rw.AddRenderer(vtk.vtkRenderer())
        rw.Render()
        name = type(rw).__name__
        ok = "gl_renderer" in _gl_info(rw)
        rw.Finalize()
        if ok and ("EGL" in name or "OSMesa" in name):
            return "egl" if "EGL" in name else "osmesa"
    except Exception:
        pass
    _start_xvfb()
    return "xvfb"


# ---------------------------------------------------------------------- data
def _mesh_polydata(verts: np.ndarray, faces: np.ndarray, normals: np.ndarray):
    import vtk
    from vtk.util import numpy_support as ns

    pd = vtk.vtkPolyData()
    pts = vtk.vtkPoints()
    pts.SetData(ns.numpy_to_vtk(np.ascontiguousarray(verts, np.float32), deep=True))
    pd.SetPoints(pts)
    cells = vtk.vtkCellArray()
    offsets = np.arange(0, 3 * len(faces) + 1, 3, dtype=np.int64)
    cells.SetData(ns.numpy_to_vtkIdTypeArray(offsets, deep=True), ns.numpy_to_vtkIdTypeArray(np.ascontiguousarray(faces.ravel(), np.int64), deep=True))
    pd.SetPolys(cells)
    n = ns.numpy_to_vtk(np.ascontiguousarray(normals, np.float32), deep=True)
    n.SetName("Normals")
    pd.GetPointData().SetNormals(n)
    return pd


def _wind_with_normals(verts: np.ndarray, faces: np.ndarray, normals: np.ndarray) -> np.ndarray:
    """The same triangles, wound counter-clockwise seen from where their normals point.

    VTK's two-sided lighting flips the normal of a triangle whose winding faces away
    from the eye; with the opposite winding the outer surface would shade black.
    """
    if len(faces) == 0:
        return faces
    tri = verts[faces]
    fn = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    agree = np.einsum("ij,ij->i", fn, normals[faces].sum(1)) >= 0
    return np.where(agree[:, None], faces, faces[:, ::-1])


def _lines_polydata(points: np.ndarray, offsets: np.ndarray, lengths: np.ndarray):
    import vtk
    from vtk.util import numpy_support as ns

    pd = vtk.vtkPolyData()
    pts = vtk.vtkPoints()
    pts.SetData(ns.numpy_to_vtk(np.ascontiguousarray(points, np.float32), deep=True))
    pd.SetPoints(pts)
    cells = vtk.vtkCellArray()
    cell_off = np.concatenate([[0], np.cumsum(lengths)]).astype(np.int64)
    conn = np.arange(int(cell_off[-1]), dtype=np.int64)
    if not np.array_equal(cell_off[:-1], offsets):  # points not stored streamline after streamline
        conn = np.concatenate([np.arange(o, o + n) for o, n in zip(offsets, lengths)]).astype(np.int64)
    cells.SetData(ns.numpy_to_vtkIdTypeArray(cell_off, deep=True), ns.numpy_to_vtkIdTypeArray(conn, deep=True))
    pd.SetLines(cells)
    return pd


def _n_triangles(pd) -> int:
    """Triangles of a polydata's polygons and triangle strips (a strip of n points is n - 2)."""
    from vtk.util import numpy_support as ns

    n = 0
    polys = pd.GetPolys()
    if polys.GetNumberOfCells():
        off = ns.vtk_to_numpy(polys.GetOffsetsArray())
        n += int(np.sum(np.diff(off) - 2))
    strips = pd.GetStrips()
    if strips.GetNumberOfCells():
        off = ns.vtk_to_numpy(strips.GetOffsetsArray())
        n += int(np.sum(np.diff(off) - 2))
    return n


# ---------------------------------------------------------------------- scenes
def _illustrative(ren, surface, ssao_radius: float, ssao_kernel: int) -> None:
    """Scene ``c``'s extras on ``ren``: silhouette edges of ``surface`` for the renderer's
    camera, and the render passes SSAA(SSAO(the usual render steps)), as PyVista builds them."""
    import vtk

    sil = vtk.vtkPolyDataSilhouette()
    sil.SetInputData(surface)
    sil.SetCamera(ren.GetActiveCamera())       # re-extracted whenever the camera moves
    sil.SetEnableFeatureAngle(False)
    sil.BorderEdgesOff()
    lm = vtk.vtkPolyDataMapper()
    lm.SetInputConnection(sil.GetOutputPort())
    lm.ScalarVisibilityOff()
    lm.SetResolveCoincidentTopologyToPolygonOffset()
    la = vtk.vtkActor()
    la.SetMapper(lm)
    la.GetProperty().SetColor(0.0, 0.0, 0.0)
    la.GetProperty().SetLineWidth(2.0)
    ren.AddActor(la)
    steps = vtk.vtkRenderStepsPass()
    ssao = vtk.vtkSSAOPass()
    ssao.SetDelegatePass(steps)
    ssao.SetRadius(ssao_radius)
    ssao.SetBias(0.005 * ssao_radius / 0.5)
    ssao.SetKernelSize(ssao_kernel)
    ssao.BlurOn()
    ssaa = vtk.vtkSSAAPass()
    ssaa.SetDelegatePass(ssao)
    ren.SetPass(ssaa)


def build_scene(kind: str, surface, fibers, tube_radius: float, peeling: bool, ssao_radius: float = 4.0, ssao_kernel: int = 256):
    """A renderer for scene ``kind`` (``'a'``, ``'b'`` or ``'c'``); returns ``(renderer, triangles, setup_s)``."""
    import vtk

    t0 = time.perf_counter()
    ren = vtk.vtkRenderer()
    ren.SetBackground(1.0, 1.0, 1.0)
    sm = vtk.vtkPolyDataMapper()
    sm.SetInputData(surface)
    sm.ScalarVisibilityOff()
    sa = vtk.vtkActor()
    sa.SetMapper(sm)
    sa.GetProperty().SetColor(0.85, 0.82, 0.78)
    ren.AddActor(sa)
    triangles = _n_triangles(surface)
    fm = vtk.vtkPolyDataMapper()
    fm.ScalarVisibilityOff()
    fa = vtk.vtkActor()
    fa.SetMapper(fm)
    fa.GetProperty().SetColor(0.75, 0.1, 0.1)
    if kind == "a":
        fm.SetInputData(fibers)
        fa.GetProperty().SetLineWidth(1.0)
    elif kind in ("b", "c"):
        tubes = vtk.vtkTubeFilter()
        tubes.SetInputData(fibers)
        tubes.SetNumberOfSides(8)
        tubes.SetRadius(tube_radius)
        tubes.CappingOff()
        tubes.Update()
        fm.SetInputData(tubes.GetOutput())
        triangles += _n_triangles(tubes.GetOutput())
        if kind == "c":
            fa.GetProperty().SetColor(0.0, 0.0, 0.0)
            _illustrative(ren, surface, ssao_radius, ssao_kernel)
        else:
            sa.GetProperty().SetOpacity(0.3)
        if kind == "b" and peeling:
            ren.SetUseDepthPeeling(1)
            ren.SetMaximumNumberOfPeels(8)
            ren.SetOcclusionRatio(0.0)
    else:
        raise ValueError(f"scene {kind!r}: expected 'a', 'b' or 'c'")
    ren.AddActor(fa)
    return ren, triangles, time.perf_counter() - t0


def _set_camera(ren, settings: dict) -> None:
    cam = ren.GetActiveCamera()
    cam.SetPosition(*settings["position"])
    cam.SetFocalPoint(*settings["focal_point"])
    cam.SetViewUp(*settings["view_up"])
    cam.SetViewAngle(settings["view_angle"])
    cam.SetClippingRange(*settings["clipping_range"])


def run_scene(kind: str, scene, surface, fibers, bounds, frames: int, tube_radius: float, peeling: bool, save: Path | None = None,
              ssao_radius: float = 4.0, ssao_kernel: int = 256) -> dict:
    """Time an orbit of ``frames`` frames of scene ``kind`` after ``WARMUP`` frames."""
    import vtk

    rw = _window(scene.size)
    ren, triangles, setup = build_scene(kind, surface, fibers, tube_radius, peeling, ssao_radius, ssao_kernel)
    if kind == "b" and peeling:
        rw.SetAlphaBitPlanes(1)
    rw.AddRenderer(ren)
    w2i = vtk.vtkWindowToImageFilter()
    w2i.SetInput(rw)
    w2i.SetInputBufferTypeToRGBA()
    w2i.ReadFrontBufferOff()
    w2i.ShouldRerenderOff()
    if save is not None:  # the graph's own view, to compare the framing with inkgraph's figure
        _set_camera(ren, vtk_camera_of(scene.view, bounds, scene.size))
        rw.Render()
        w2i.Modified()
        w2i.Update()
        _save_png(w2i.GetOutput(), save / f"vtk_{kind}.png")
    times = []
    for i in range(-WARMUP, frames):
        _set_camera(ren, vtk_camera_of(orbit_view(scene.view, i, frames), bounds, scene.size))
        t = time.perf_counter()
        rw.Render()
        w2i.Modified()
        w2i.Update()
        dt = time.perf_counter() - t
        if i >= 0:
            times.append(dt)
    info = _gl_info(rw)
    transparency = None
    if kind == "b":
        transparency = "depth_peeling" if ren.GetLastRenderingUsedDepthPeeling() else ("oit" if ren.GetUseOIT() else "blend")
    rw.Finalize()
    med = statistics.median(times)
    return {
        "scene": kind,
        "setup_s": setup,
        "frames": frames,
        "warmup": WARMUP,
        "median_s": med,
        "min_s": min(times),
        "fps": 1.0 / med,
        "triangles": triangles,
        "transparency": transparency,
        **info,
    }


def _save_png(image, path: Path) -> None:
    import vtk

    path.parent.mkdir(parents=True, exist_ok=True)
    writer = vtk.vtkPNGWriter()
    writer.SetFileName(str(path))
    writer.SetInputData(image)
    writer.Write()


def main() -> None:
    args = [a for i, a in enumerate(sys.argv[1:], 1) if not a.startswith("--") and not sys.argv[i - 1].startswith("--")]
    graph = Path(args[0]) if args else default_graph()
    frames = arg("frames", 20)
    from inkgraph.executor import parse_size

    size = parse_size(arg("size", "")) if "--size" in sys.argv else None
    scenes = arg("scenes", "a,b").split(",")
    ssao_radius = arg("ssao-radius", 4.0)
    ssao_kernel = arg("ssao-kernel", 256)
    tube_radius = arg("tube-radius", 0.5)
    peeling = bool(arg("peeling", 0))
    save = Path(arg("save", "")) if "--save" in sys.argv else None
    backend = offscreen_backend(bool(arg("xvfb", 0)))

    import vtk

    scene = scene_of(graph, size)
    t0 = time.perf_counter()
    verts, faces, normals = iso_mesh(scene)
    faces = _wind_with_normals(verts, faces, normals)
    sl = streamlines_of(scene)
    data_s = time.perf_counter() - t0
    bounds = [np.stack([verts.min(0), verts.max(0)]), sl.bounds]
    surface = _mesh_polydata(verts, faces, normals)
    fibers = _lines_polydata(sl.points, sl.offsets, sl.lengths)
    for kind in scenes:
        r = run_scene(kind, scene, surface, fibers, bounds, frames, tube_radius, peeling, save, ssao_radius, ssao_kernel)
        emit(
            bench="vtk_compare",
            graph=scene.graph.name,
            size=list(scene.size),
            streamlines=sl.n_streamlines,
            surface_triangles=int(len(faces)),
            tube_radius_mm=tube_radius if kind in ("b", "c") else None,
            ssao_radius_mm=ssao_radius if kind == "c" else None,
            ssao_kernel=ssao_kernel if kind == "c" else None,
            data_s=data_s,
            vtk=vtk.vtkVersion.GetVTKVersion(),
            backend=backend,
            host=platform.node(),
            cores=os.cpu_count(),
            **r,
        )


if __name__ == "__main__":
    main()
