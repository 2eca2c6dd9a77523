"""The comparison scene of a graph, without any GL: mesh, streamlines, view and size.

Both sides of the VTK comparison draw what this module reads from an inkgraph graph
file: the iso-surface that the graph's ``IsoExtract`` makes (its threshold and
smoothing, extracted with inkgraph's own CPU marching cubes, so the triangles are
the same), the streamlines of the graph's ``StreamlinesSource`` (or the bundled
750), the graph's view and its frame size.  Nothing here creates a GL context, so
a VTK process can import it without touching inkgraph's GL stack.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

import inkgraph
from inkgraph.camera import make_camera
from inkgraph.meshes import marching_cubes_world
from inkgraph.readers import read_streamlines, read_volume
from inkgraph.resources import presets_root, resolve_path
from inkgraph.view import View

DEFAULT_STREAMLINES = "builtin:bundles/all_bundles.trx"


def default_graph() -> Path:
    """``fig01_in_situ.json`` if the presets have it, else ``fig10_halo_see_through.json``
    (the brain with fibers), else ``hatched_brain.json``."""
    root = presets_root()
    for name in ("fig01_in_situ.json", "fig10_halo_see_through.json", "hatched_brain.json"):
        if (root / name).exists():
            return root / name
    raise FileNotFoundError(f"no preset graph in {root}")


@dataclass
class Scene:
    """What both renderers draw.

    Attributes
    ----------
    graph : Path
    volume : Path
    threshold, smooth : float
        ``IsoExtract`` parameters of the graph.
    streamlines : Path
    view : View
    size : (int, int)
        Output width and height in pixels.
    """

    graph: Path
    volume: Path
    threshold: float
    smooth: float
    streamlines: Path
    view: View
    size: tuple[int, int]


def scene_of(graph_path: str | Path, size: tuple[int, int] | None = None) -> Scene:
    """Read the comparison scene from a graph file.

    Raises
    ------
    inkgraph.GraphError
        When the graph has no ``IsoExtract`` fed by a ``VolumeSource``.
    """
    graph = inkgraph.load(graph_path)
    specs = graph.nodes
    iso = next((s for s in specs.values() if s.type == "IsoExtract"), None)
    if iso is None:
        raise inkgraph.GraphError(f"{graph_path}: has no IsoExtract node to compare against")
    src = next((l.src for l in graph.links if l.dst == iso.id and l.dst_port == "volume"), None)
    if src is None or specs[src].type != "VolumeSource":
        raise inkgraph.GraphError(f"{graph_path}: IsoExtract {iso.id!r} is not fed by a VolumeSource")
    # the defaults of IsoExtract's Params when the graph leaves them out
    from inkgraph.nodes import IsoExtract, StreamlinesSource, VolumeSource

    p = IsoExtract.Params(**iso.params)
    vol_path = VolumeSource.Params(**specs[src].params).path
    sl = next((s for s in specs.values() if s.type == "StreamlinesSource"), None)
    sl_path = StreamlinesSource.Params(**sl.params).path if sl else DEFAULT_STREAMLINES
    return Scene(
        graph=Path(graph_path),
        volume=resolve_path(vol_path, graph.base_dir),
        threshold=float(p.threshold),
        smooth=float(p.smooth),
        streamlines=resolve_path(sl_path, graph.base_dir),
        view=graph.view,
        size=tuple(size or graph.settings.size),
    )


def iso_mesh(scene: Scene) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``IsoExtract``'s CPU path: gaussian smoothing, then marching cubes in world mm.

    Returns
    -------
    verts : (N, 3) float64
    faces : (M, 3) int64
    normals : (N, 3) float64
    """
    vol = read_volume(scene.volume)
    array = vol.array
    if scene.smooth > 0:
        from scipy.ndimage import gaussian_filter

        array = gaussian_filter(array, scene.smooth, mode="nearest")  # as nodes/iso_extract.py
    return marching_cubes_world(array, vol.affine, scene.threshold)


def orbit_view(view: View, i: int, frames: int) -> View:
    """Frame ``i`` of an orbit of ``frames`` steps: azimuth advanced by ``360 (i + 1) / frames``."""
    return view.model_copy(update={"azimuth": view.azimuth + 360.0 * (i + 1) / frames})


def vtk_camera_of(view: View, bounds: list[np.ndarray], size: tuple[int, int]) -> dict:
    """inkgraph's camera for ``view`` as VTK camera settings.

    Returns
    -------
    dict
        ``position``, ``focal_point``, ``view_up`` (3-tuples), ``view_angle`` (vertical,
        degrees) and ``clipping_range`` (near, far in mm), so a ``vtkCamera`` set from it
        frames the scene as inkgraph's perspective camera does.
    """
    import math

    cam = make_camera(view, bounds, size)
    w, h = size
    # make_camera narrows the field of view about the shorter side by zoom
    tan_half = math.tan(math.radians(view.fov) / 2) / view.zoom * h / min(w, h)
    return {
        "position": tuple(float(x) for x in cam.eye),
        "focal_point": tuple(float(x) for x in cam.center),
        "view_up": tuple(float(x) for x in cam.view[1, :3]),
        "view_angle": math.degrees(2 * math.atan(tan_half)),
        "clipping_range": (cam.near, cam.far),
    }


def streamlines_of(scene: Scene):
    """The scene's :class:`~inkgraph.ports.StreamlinesData` (CPU arrays only)."""
    return read_streamlines(scene.streamlines)
