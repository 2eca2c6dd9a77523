"""Strict shaders: every variant the nodes can ask for compiles, and a misspelt define
or uniform is an error naming the file, the name and the program."""
from __future__ import annotations

import json
import subprocess
import sys
import typing
from pathlib import Path

import pytest

from inkgraph import ShaderError
from inkgraph.graph import RenderSettings
from inkgraph.gpu.shaders import ShaderSource
from inkgraph.nodes import SSAO, HatchLayer
from inkgraph.nodes.composite import MAX_LAYERS
from inkgraph.resources import shader_root

BOOL = (False, True)


def _max_len(model, field: str) -> int:
    return next(m.max_length for m in model.model_fields[field].metadata if hasattr(m, "max_length"))


def _bounds(model, field: str) -> range:
    meta = model.model_fields[field].metadata
    lo = next(m.ge for m in meta if hasattr(m, "ge"))
    hi = next(m.le for m in meta if hasattr(m, "le"))
    return range(lo, hi + 1)


def _choices(model, field: str) -> tuple:
    return typing.get_args(model.model_fields[field].annotation)


def variants() -> dict[str, dict[str, tuple]]:
    """Shader name to each define's values, as the nodes derive them from their params
    (the `ctx.program` calls in nodes/ and the output stage's resolve)."""
    hatch = HatchLayer.Params
    return {
        "hatch": {
            "LAYERS": tuple(range(1, _max_len(hatch, "directions") + 1)),   # one per direction
            "SURFACE": tuple(range(len(_choices(hatch, "surface")))),        # index of the surface choice
            "OCTAVES": BOOL,        # zoom_adapt == "octaves"
            "WOBBLE": BOOL,         # wobble > 0
            "AO_GUIDED": BOOL,      # ao_guided and an AO input
            "ALL_OBJECTS": BOOL,    # no objects listed
            "HALO": BOOL,           # a halo input
        },
        "composite": {
            "BINARY": BOOL,         # style == "print"
            "LAYERS": tuple(range(MAX_LAYERS + 1)),
            "CUT": BOOL,
            "CUT_LAYERS": tuple(range(MAX_LAYERS + 1)),
            "SAME_SIZE": BOOL,
        },
        "ssao": {"WITH_DEPTH": BOOL, "SAMPLES": tuple(_bounds(SSAO.Params, "samples"))},
        "plane_contour": {"CONTOUR": BOOL, "OUTLINE": BOOL},
        "halo": {"DEPTH_SORTED": BOOL, "GRID": (3, 5), "ROWS": BOOL},   # GRID 3 in a preview frame (halo.PREVIEW_GRID); ROWS: the first of its two passes
        # the output stage resolves supersampled RGBA8 frames (ssaa 1 reads them directly)
        "resolve": {"FACTOR": tuple(s for s in _bounds(RenderSettings, "ssaa") if s > 1)},
        # a print Composite makes each ssaa x ssaa block black or white (ssaa 1 needs no pass)
        "composite_print": {"FACTOR": tuple(s for s in _bounds(RenderSettings, "ssaa") if s > 1)},
        # the editor's drag frames, drawn smaller, scaled up to the preview's size
        "upscale": {},
        # a print threshold (settings.threshold) of a resolved RGBA8 frame
        "print_threshold": {},
        "annotate": {}, "composite_fibers": {"ANALYTIC": BOOL},
        # analytic anti-aliasing (settings.antialias): the strips' shares of each pixel, and the second draw behind them
        "fiber": {"SHARED_STYLE": BOOL, "ORIENTATION": BOOL, "SEGMENT_DATA": BOOL, "ANALYTIC": BOOL, "BEHIND_PASS": BOOL,
                  "THINNED": BOOL},   # a dense tractogram's thinned final frame: the segments drawn, by index
        "gbuffer": {}, "marching_cubes": {}, "plane_mask": {}, "hatch_erase": {},
        "ssao_denoise": {}, "stipple": {}, "plane_slice": {},
        "plane_grid": {"COORDS": BOOL},
        "activation": {"SURFACE": BOOL},
        # an outline bundle (FiberRender emphasis "outline"): envelope, row distances, ring
        "bundle_outline": {"PASS": (0, 1, 2)},
    }


# defines a shader tests that no node sets, so every program takes their #ifndef default
LEFT_AT_DEFAULT = {"fiber": {"INSTANCED"}}


def test_the_table_covers_every_shader_and_every_define_it_tests():
    roots = [Path(shader_root())]
    table = variants()
    assert sorted(table) == sorted(p.stem for p in roots[0].glob("*.glsl"))
    for name, defines in table.items():
        src = ShaderSource.load(name, roots)
        assert sorted(defines) == sorted(set(src.define_names()) - LEFT_AT_DEFAULT.get(name, set())), name
    assert len(table["hatch"]["LAYERS"]) == 4 and len(table["hatch"]["SURFACE"]) == 4
    assert len(table["ssao"]["SAMPLES"]) == 61


_COMPILE_ALL = """
import itertools, json, sys
sys.path.insert(0, sys.argv[1])
from test_shaders import variants
from inkgraph.gpu.runtime import GPURuntime
rt = GPURuntime()
counts = {}
for name, defines in variants().items():
    keys = sorted(defines)
    n = 0
    for values in itertools.product(*(defines[k] for k in keys)):
        rt.program(name, dict(zip(keys, values)))
        n += 1
    rt.reset_caches()   # llvmpipe keeps each program's machine code: free them per shader
    counts[name] = n
print(json.dumps(counts))
rt.release()
"""


def test_every_shader_variant_the_nodes_can_ask_for_compiles():
    # in a process of its own, so the ~1 500 programs do not stay in the tests' context
    p = subprocess.run([sys.executable, "-c", _COMPILE_ALL, str(Path(__file__).parent)], capture_output=True, text=True, timeout=600)
    assert p.returncode == 0, p.stderr[-3000:]
    counts = json.loads(p.stdout.strip().splitlines()[-1])
    assert counts["hatch"] == 4 * 4 * 2**5 and counts["composite"] == 2 * 9 * 2 * 9 * 2
    assert counts["ssao"] == 2 * 61 and counts["resolve"] == 7 and counts["stipple"] == 1


def test_a_misspelt_define_is_an_error_naming_file_define_and_program(gl):
    with pytest.raises(ShaderError) as e:
        gl.program("hatch", {"LAYERS": 1, "WOBLE": True})
    assert str(e.value) == (
        "hatch.glsl: unknown define 'WOBLE' in program hatch(LAYERS=1, WOBLE=1); "
        "its defines are ALL_OBJECTS, AO_GUIDED, HALO, LAYERS, OCTAVES, SURFACE, WOBBLE"
    )


def test_a_misspelt_uniform_is_an_error_naming_file_uniform_and_program(gl):
    prog = gl.program("resolve", {"FACTOR": 2})
    with pytest.raises(ShaderError) as e:
        gl.set_uniforms(prog, t_imag=0)
    assert str(e.value) == "resolve.glsl: unknown uniform 't_imag' in program resolve(FACTOR=2); it declares t_image"
    gl.set_uniforms(prog, t_image=0)
    assert prog["t_image"].value == 0


def test_a_declared_uniform_the_variant_compiled_out_is_allowed(gl):
    # without a halo input the hatching never reads t_halo: GLSL drops it from the program
    prog = gl.program("hatch", {"LAYERS": 1, "HALO": False})
    assert "t_halo" not in prog
    gl.set_uniforms(prog, t_halo=2, u_halo_thin=0.5)      # declared in hatch.glsl: no error
    with pytest.raises(ShaderError, match=r"^hatch.glsl: unknown uniform 'u_halo_thinn' in program hatch\(HALO=0, LAYERS=1\); it declares "):
        gl.set_uniforms(prog, u_halo_thinn=0.5)


def test_a_program_made_elsewhere_cannot_be_checked_so_unknown_names_fail(gl):
    prog = gl.ctx.program(vertex_shader="#version 430\nvoid main() { gl_Position = vec4(0.0); }",
                          fragment_shader="#version 430\nout vec4 c;\nvoid main() { c = vec4(1.0); }")
    try:
        with pytest.raises(ShaderError, match="not active in a program this runtime did not compile"):
            gl.set_uniforms(prog, u_anything=1.0)
    finally:
        prog.release()


def test_comments_do_not_declare_uniforms_or_mention_defines():
    src = ShaderSource("x.glsl", "// uniform float u_ghost;\n/* #ifdef GHOST */\nuniform vec2 u_size, u_other[3];\n#if REAL\n#endif\n")
    assert src.uniform_names() == {"u_size", "u_other"}
    assert src.define_names() == ["REAL"]
    with pytest.raises(ShaderError, match="unknown define 'GHOST'"):
        src.check_defines({"GHOST": 1}, "x()")
