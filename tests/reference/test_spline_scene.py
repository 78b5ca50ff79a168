"""The course seed's spline question through the whole scene path (acceptance 1).

"Qual a posição depois de 4 segundos?" — danca.x3d (../shared, the seed) and
scenes/spline.x3d (its copy in this repository): a TimeSensor (cycleInterval 8,
loop) drives a SplinePositionInterpolator whose value goes into the sphere's
Transform.  Values come from X3D-NOTES section 6.2 (worked check, float64):
the keys are uniform there, so the standard's form and the seed's agree.
The non-uniform table (keys 0, 0.25, 1; values 0, 1, 3) is where they differ,
and it is checked through a ROUTE too, in both forms.

Everything here goes load → evaluate (TimeSensor, cascade, interpolator) →
FieldValues, and the image goes through flatten and Embree, never the
interpolate functions alone.
"""

import numpy as np
import pytest
from numpy.testing import assert_allclose

import x3dtrace
from tests.conftest import ROOT, course, requires_shared, x3d
from x3dtrace.animation.values import evaluate

OURS = ROOT / "scenes" / "spline.x3d"
SCENES = [pytest.param(OURS, id="scenes/spline.x3d"),
          pytest.param(course("animacoes/danca/danca.x3d"), id="danca",
                       marks=requires_shared)]

#: X3D-NOTES 6.2 worked check: fraction → position (uniform keys: spec = seed).
TABLE = [(0.1, (-4.25, 0, 0)), (0.3, (-2, 0, 0)), (0.45, (-0.5, -0.6875, 0)),
         (0.5, (0, 0, 0)), (0.9, (4.25, 0, 0))]


def translation(scene, t, **kw):
    return evaluate(scene.graph, t, **kw).get(scene.graph.node("esfera"), "translation")


@pytest.mark.parametrize("path", SCENES)
def test_sphere_is_at_the_origin_after_4_seconds(path):
    scene = x3dtrace.load(path)
    assert_allclose(translation(scene, 4.0), (0, 0, 0), rtol=0, atol=1e-9)
    assert_allclose(translation(scene, 4.0, seed_splines=True), (0, 0, 0), rtol=0, atol=1e-9)


@pytest.mark.parametrize("path", SCENES)
@pytest.mark.parametrize("fraction, expected", TABLE)
@pytest.mark.parametrize("seed", [False, True], ids=["spec", "seed"])
def test_positions_at_the_tabled_fractions(path, fraction, expected, seed):
    scene = x3dtrace.load(path)
    t = 8.0 * fraction                     # 0.8, 2.4, 3.6, 4, 7.2 s
    assert_allclose(translation(scene, t, seed_splines=seed), expected, rtol=0, atol=1e-9)


@pytest.mark.parametrize("path", SCENES)
def test_the_rendered_sphere_is_centred_at_4_seconds(path):
    scene = x3dtrace.load(path)
    width, height = 81, 61                 # odd: the image centre is a pixel centre
    result = scene.render_result(width, height, spp=1, time=4.0)
    covered = result.tri >= 0
    j, i = np.nonzero(covered)
    assert covered.sum() > 100
    centroid = (i.mean() + 0.5, j.mean() + 0.5)
    assert abs(centroid[0] - width / 2) <= 0.5 and abs(centroid[1] - height / 2) <= 0.5
    assert covered[height // 2, width // 2]


@pytest.mark.parametrize("path", SCENES)
def test_the_rendered_sphere_follows_the_curve(path):
    # At fraction 0.1 the sphere is at x = −4.25: its image lies left of the centre,
    # where the camera (z = 10, fieldOfView π/4 on the smaller side) projects it.
    scene = x3dtrace.load(path)
    width, height = 81, 61
    result = scene.render_result(width, height, spp=1, time=0.8)
    j, i = np.nonzero(result.tri >= 0)
    focal = (height / 2) / np.tan(np.pi / 8)
    assert i.mean() + 0.5 == pytest.approx(width / 2 - 4.25 / 10 * focal, abs=1.0)
    assert j.mean() + 0.5 == pytest.approx(height / 2, abs=0.5)


NON_UNIFORM = x3d("""
    <TimeSensor DEF="relogio" cycleInterval="8" loop="true"/>
    <SplinePositionInterpolator DEF="move" key="0 0.25 1" keyValue="0 0 0  1 0 0  3 0 0"/>
    <Transform DEF="esfera"><Shape><Sphere/></Shape></Transform>
    <ROUTE fromNode="relogio" fromField="fraction_changed" toNode="move" toField="set_fraction"/>
    <ROUTE fromNode="move" fromField="value_changed" toNode="esfera" toField="translation"/>""")


@pytest.mark.parametrize("fraction, spec, seed", [(0.125, 0.21875, 0.3125),
                                                  (0.5, 1.62963, 1.74074),
                                                  (0.75, 2.53704, 2.59259)])
def test_non_uniform_keys_spec_and_seed_columns(fraction, spec, seed):
    scene = x3dtrace.loads(NON_UNIFORM)
    t = 8.0 * fraction                     # 1, 4, 6 s: exact in binary
    assert translation(scene, t)[0] == pytest.approx(spec, abs=5e-6)
    assert translation(scene, t, seed_splines=True)[0] == pytest.approx(seed, abs=5e-6)
    assert_allclose(translation(scene, t)[1:], (0, 0), atol=0)


def test_non_uniform_exact_values():
    # The tabled values are rounded; the exact ones (spec): 7/32, 44/27, 137/54.
    scene = x3dtrace.loads(NON_UNIFORM)
    for t, exact in [(1.0, 7 / 32), (4.0, 44 / 27), (6.0, 137 / 54)]:
        assert translation(scene, t)[0] == pytest.approx(exact, rel=1e-12)


def test_seed_splines_option_reaches_the_render():
    scene = x3dtrace.loads(NON_UNIFORM)
    spec = scene.render_result(8, 8, time=4.0)
    seed = scene.render_result(8, 8, time=4.0, seed_splines=True)
    spec_x = spec.frame.shapes[0].world_from_local[0, 3]
    seed_x = seed.frame.shapes[0].world_from_local[0, 3]
    assert spec_x == pytest.approx(44 / 27) and seed_x == pytest.approx(1.74074, abs=5e-6)
