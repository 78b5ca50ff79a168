"""The compiled shading kernel gives the same values as the term-by-term numpy
reference (shade.light_terms), which the reference tests check against the
standard; here the two are held to 1e-12 on scenes exercising every branch."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

import x3dtrace
from tests.conftest import SCENES, x3d

LIGHTS = """
  <DirectionalLight direction="0.3 -0.8 -0.5" intensity="0.7" ambientIntensity="0.2"/>
  <PointLight location="2 2 3" attenuation="1 0.2 0.05" radius="9" color="1 0.5 0.2"/>
  <SpotLight location="-2 1 4" direction="0.4 -0.2 -1" beamWidth="0.2" cutOffAngle="0.5"
             intensity="1.5"/>
  <Transform translation="0 1 0"><DirectionalLight direction="0 0 -1" color="0 0 1"/>
    <Shape><Box size="0.5 0.5 0.5"/><Appearance><Material/></Appearance></Shape></Transform>
"""
SHAPES = """
  <Transform translation="-1 0 0" scale="1 1.5 0.7"><Shape><Sphere/>
    <Appearance><Material diffuseColor="0.8 0.2 0.1" specularColor="1 1 1" shininess="0.3"
      emissiveColor="0.05 0 0" ambientIntensity="0.4"/></Appearance></Shape></Transform>
  <Transform translation="1.2 0 0" scale="-1 1 1"><Shape><Cone/>
    <Appearance><Material shininess="0" specularColor="0.2 0.2 0.2"/></Appearance></Shape>
  </Transform>
  <Shape><IndexedFaceSet solid="false" coordIndex="0 1 2 -1 0 2 3 -1">
    <Coordinate point="-3 -1 -1 3 -1 -1 3 -1 1.5 -3 -1 1.5"/>
    <Color color="1 0 0 0 1 0 0 0 1 1 1 0"/></IndexedFaceSet>
    <Appearance><Material/></Appearance></Shape>
  <Shape><Box size="0.3 0.3 0.3"/></Shape>
"""


@pytest.mark.parametrize("text", [
    x3d('<Viewpoint position="0 1 7"/>' + LIGHTS + SHAPES),
    x3d('<Viewpoint position="0 -3 6" orientation="1 0 0 0.5"/>' + SHAPES),   # headlight
])
def test_compiled_equals_numpy(text):
    scene = x3dtrace.loads(text)
    a = scene.render(96, 72, spp=1, kernel="compiled")
    b = scene.render(96, 72, spp=1, kernel="numpy")
    assert (a > 0).mean() > 0.2
    assert_allclose(a, b, rtol=0, atol=1e-6)      # float32 output; values agree to rounding


def test_compiled_equals_numpy_in_float64():
    """Below float32 output rounding: both paths on the same hits, normals and lighting."""
    from x3dtrace.render import sample_offsets
    from x3dtrace.shading.equation import shade
    from x3dtrace.shading.integrator import trace
    from x3dtrace.shading.compiled import ShadingTables, shade_surface, shading_normals
    from x3dtrace.shading.surface import shading_normals as reference_normals
    from x3dtrace.shading.surface import surface
    from x3dtrace.trace.accel import Accelerator

    scene = x3dtrace.loads(x3d('<Viewpoint position="0 1 7"/>' + LIGHTS + SHAPES))
    frame = scene.render_result(64, 48, shadows="all").frame
    assert all(light.shadows for light in frame.lights[:-1])
    accel = Accelerator(frame.mesh.positions, frame.mesh.triangles, frame.camera.position)
    origins, d = frame.camera.primary_rows(0, 48, 64, 48, sample_offsets(1))
    hits = trace(frame, accel, origins, d, frame.camera.near, frame.camera.far)
    unit = d[hits.ray].astype(float)
    unit /= np.linalg.norm(unit, axis=1, keepdims=True)
    args = (frame, unit, hits.tri, hits.u, hits.v, hits.ng)
    assert len(hits.ray) > 500
    assert_allclose(shading_normals(*args), reference_normals(*args), rtol=0, atol=1e-12)
    s = surface(frame, hits.points, unit, hits.tri, hits.u, hits.v, hits.ng)
    visibility = np.random.default_rng(0).uniform(size=(len(hits.ray), len(frame.lights)))
    for vis in (None, visibility):
        fast = shade_surface(frame, ShadingTables.of(frame), s, vis)
        assert_allclose(fast, shade(frame, s, vis), rtol=1e-12, atol=1e-12)


def test_seed_cube_with_either_kernel():
    scene = x3dtrace.load(SCENES / "cube.x3d")
    for kernel in ("compiled", "numpy"):
        image = scene.render(151, 101, kernel=kernel)
        assert tuple(x3dtrace.to_8bit(image)[50, 75]) == (168, 168, 15)
