"""Textures are read through sampler objects: a node never changes the filter of a
texture it did not create, and a sampler never outlives its draw."""
from __future__ import annotations

import moderngl
import numpy as np
import pytest

from inkgraph import GPUError, testing
from inkgraph.nodes import Composite, GBuffer, Halo, HatchLayer

_PROBE = (
    '#include "lib/fullscreen.glsl"\n#if defined FRAGMENT_SHADER\nuniform sampler2D t_image;\nout vec4 f_color;\n'
    "void main() { f_color = texture(t_image, vec2(0.5, 0.5)); }\n#endif\n"
)
LINEAR = (moderngl.LINEAR, moderngl.LINEAR)
NEAREST = (moderngl.NEAREST, moderngl.NEAREST)


def _probe(gl, prog) -> int:
    """What the probe reads halfway between the two texels of unit 0."""
    out = gl.pool.acquire((1, 1), 4, "f1")
    try:
        with gl.target([out]):
            gl.set_uniforms(prog, t_image=0)
            gl.draw_fullscreen(prog)
        return int(gl.read_texture(out)[0, 0, 0])
    finally:
        gl.pool.release(out)


def test_a_sampler_decides_the_filter_for_its_draw_only(gl, tmp_path):
    (tmp_path / "probe.glsl").write_text(_PROBE)
    prog = gl.program("probe", root=tmp_path)
    tex = gl.upload_texture(np.array([[0, 255]], np.uint8))      # a pooled texture: nearest
    try:
        with gl.sampling((0, tex, "linear")):
            assert 126 <= _probe(gl, prog) <= 129                # halfway, linearly
        assert tex.filter == NEAREST                             # its own state untouched
        tex.use(0)
        assert _probe(gl, prog) == 255                           # the sampler is gone: nearest again
        with gl.sampling((0, tex, "nearest")):
            tex.filter = LINEAR                                  # whatever the texture says
            assert _probe(gl, prog) == 255
        assert _probe(gl, prog) in (127, 128)
    finally:
        gl.pool.release(tex)
    assert gl.sampler("linear") is gl.sampler("linear")          # made once per context
    with pytest.raises(GPUError, match="^sampler filter 'cubic': must be one of nearest, linear$"):
        gl.sampler("cubic")


def _scene():
    sphere = testing.uv_sphere(40.0)
    cam = testing.camera([sphere.bounds], (48, 48))
    gb = testing.run_node(GBuffer(), camera=cam, meshes=[sphere])["gbuffer"]
    return cam, gb


def _linear(value):
    value.texture.filter = LINEAR        # as the test, its creator, may set it
    return value


def test_nodes_leave_their_inputs_filter_state_alone(gl):
    cam, gb = _scene()
    gb.position.filter = NEAREST
    ao = _linear(testing.texture(np.full((48, 48), 200, np.uint8)))
    halo_in = _linear(testing.texture(np.zeros((48, 48), np.uint8)))
    halo_in.camera = cam
    testing.run_node(HatchLayer({"spacing": 6.0}), camera=cam, gbuffer=gb, ao=ao, halo=halo_in)
    assert gb.position.filter == NEAREST and ao.texture.filter == LINEAR and halo_in.texture.filter == LINEAR
    fibers = _linear(testing.texture(np.zeros((48, 48, 4), np.uint8)))
    fibers.camera = cam
    testing.run_node(Halo({"width": 4.0}), camera=cam, fibers=fibers)
    assert fibers.texture.filter == LINEAR
    layer = _linear(testing.texture(np.full((48, 48), 255, np.uint8), display="ink"))
    layer.camera = cam
    image = testing.run_node(Composite(), camera=cam, layers=[layer])["image"]
    assert layer.texture.filter == LINEAR
    assert (testing.read(image)[..., :3] == 0).all()            # the all-ink layer drawn
    testing.release_all()
