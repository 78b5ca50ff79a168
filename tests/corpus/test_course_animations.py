"""The course's animated scenes against X_ITE at t = 0.5, 1.5 and 3 s (acceptance 2).

Reference images: X_ITE 15.0.1, 320×240, Shading PHONG, antialiasing off,
taken 0.5, 1.5 and 3 s after the sensors start (xite/index.json "times"),
which is x3dtrace's t since its clock starts at load (X3D-NOTES "Reference
values").  X_ITE removes a viewpoint's roll, so the comparison does too.

* avatar_animado, onda, piramide: meshes only; at least 99 % of the pixels
  both images cover are within 2 levels, at every time.
* danca is one Sphere, so it has no mesh pixels: X_ITE's sphere is its own
  coarser tessellation, so only the silhouette and coverage are held, loosely,
  and the figures are reported (tools/compare_refs.py prints the table).
* voltas is textured (ImageTexture, a later issue): excluded.
"""

import warnings

import pytest

import x3dtrace
from tests.conftest import COURSE, requires_shared
from x3dtrace.diagnostics.compare import compare_scene

pytestmark = [requires_shared, pytest.mark.corpus]

TIMES = (0.5, 1.5, 3.0)
MESH_SCENES = ("avatar_animado", "onda", "piramide")


def reference(name: str, t: float):
    return COURSE / "xite" / "animacoes" / name / f"{name}_t{t:.1f}.png"


def compare(name: str, t: float):
    scene = x3dtrace.load(COURSE / "3D" / "animacoes" / name / f"{name}.x3d")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", x3dtrace.X3DWarning)
        return compare_scene(scene, reference(name, t), time=t, straighten_horizon=True)


def test_every_animated_scene_has_its_three_references():
    names = sorted(p.name for p in (COURSE / "3D" / "animacoes").iterdir() if p.is_dir())
    assert names == ["avatar_animado", "danca", "onda", "piramide", "voltas"]
    for name in names:
        for t in TIMES:
            assert reference(name, t).is_file(), reference(name, t)


@pytest.mark.parametrize("t", TIMES)
@pytest.mark.parametrize("name", MESH_SCENES)
def test_meshes_match_xite(name, t):
    cmp = compare(name, t)
    assert cmp.flat.pixels > 500
    assert cmp.flat.fraction_within >= 0.99, cmp.flat
    assert cmp.coverage_mismatch < 0.01, cmp.coverage_mismatch


@pytest.mark.parametrize("t", TIMES)
def test_danca_sphere_is_where_xite_draws_it(t):
    # All Sphere: only curved pixels.  Had the time or the spline been off, the
    # moving sphere's coverage would differ by a crescent of hundreds of pixels;
    # it differs by its tessellated rim only (under 0.2 % of the image).
    cmp = compare("danca", t)
    assert cmp.flat.pixels == 0
    assert cmp.curved.pixels > 2000
    assert cmp.coverage_mismatch < 0.002, cmp.coverage_mismatch
    assert cmp.curved.fraction_within >= 0.8, cmp.curved


def test_danca_seed_and_spec_splines_agree_on_its_uniform_keys():
    scene = x3dtrace.load(COURSE / "3D" / "animacoes" / "danca" / "danca.x3d")
    for t in TIMES:
        a = scene.render(64, 48, time=t)
        b = scene.render(64, 48, time=t, seed_splines=True)
        assert (a == b).all()
