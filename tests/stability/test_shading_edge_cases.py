"""Edge cases of the X3D lighting equation: defined values, no NaN, exact where exact.

Reference: the equation as docs/computing.md states it (X3D-NOTES 1.1),
evaluated by hand here:

    I = OE + Σ on·att·spot·IL·(Ia·OD·Oa + I·OD·(N⊙L) + I·OS·(N⊙H)^(128·shininess))

with ⊙ = max(dot, 0), att = 1/max(a1 + a2·dL + a3·dL², 1), 0⁰ = 1, and N·H taken
as 0 where L = −V (H undefined).  Scenes are a two-sided unit-normal plane at
z = 0 seen by an orthographic camera along a chosen direction, so that N, V and
L are exact at every pixel; both shading kernels (numba "compiled" and the
term-by-term "numpy" one) must give the value to 1e-6.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

import x3dtrace
from tests.conftest import x3d
from x3dtrace import X3DError

OD = np.array([0.6, 0.4, 0.2])
OS = np.array([0.25, 0.45, 0.65])
KERNELS = ["compiled", "numpy"]


def plane(shininess=0.2, ambient=0.0, emissive=(0, 0, 0), solid="false", size=4):
    e = " ".join(map(str, emissive))
    h = size / 2
    return (f'<Shape><Appearance><Material diffuseColor="{OD[0]} {OD[1]} {OD[2]}" '
            f'specularColor="{OS[0]} {OS[1]} {OS[2]}" shininess="{shininess}" '
            f'ambientIntensity="{ambient}" emissiveColor="{e}"/></Appearance>'
            f'<IndexedFaceSet solid="{solid}" coordIndex="0 1 2 3 -1"><Coordinate point="'
            f'{-h} {-h} 0 {h} {-h} 0 {h} {h} 0 {-h} {h} 0"/></IndexedFaceSet></Shape>')


def ortho_view(angle=0.0, distance=5.0) -> str:
    """Looking at the origin along −(sin a, 0, cos a): V = (sin a, 0, cos a) everywhere."""
    x, z = distance * math.sin(angle), distance * math.cos(angle)
    return (f'<OrthoViewpoint position="{x!r} 0 {z!r}" '
            f'orientation="0 1 0 {angle!r}" fieldOfView="-0.5 -0.5 0.5 0.5"/>'
            '<NavigationInfo headlight="false"/>')


def centre(body, kernel, size=9, **kw):
    result = x3dtrace.loads(x3d(body)).render_result(size, size, spp=1, kernel=kernel, **kw)
    assert np.all(np.isfinite(result.color))
    assert result.alpha[size // 2, size // 2] == 1
    return result.color[size // 2, size // 2].astype(np.float64), result


# -- the half vector ------------------------------------------------------------------------

@pytest.mark.parametrize("kernel", KERNELS)
@pytest.mark.parametrize("shininess, spec", [(0.2, 0.0), (0.0, 1.0)],
                         ids=["shininess 0.2: (N·H)^25.6 = 0", "shininess 0: 0^0 = 1"])
def test_light_straight_at_the_viewer_L_equals_minus_V(kernel, shininess, spec):
    """V = +z, light travelling +z (L = −z): N·L = −1 → no diffuse; H undefined →
    N·H = 0 → specular 0^(128·s), i.e. 0, or 1 when shininess is 0."""
    body = ortho_view() + '<DirectionalLight direction="0 0 1"/>' + plane(shininess)
    value, _ = centre(body, kernel)
    assert_allclose(value, spec * OS, rtol=0, atol=1e-6)


@pytest.mark.parametrize("kernel", KERNELS)
@pytest.mark.parametrize("shininess, spec", [(0.2, 0.0), (0.0, 1.0)])
def test_half_vector_in_the_surface_plane(kernel, shininess, spec):
    """V = (0.6, 0, 0.8), L = (0.6, 0, −0.8): H = (1, 0, 0) ⟂ N, so N·H = 0 (to
    rounding) with H defined: specular 0, or 0⁰ = 1 at shininess 0."""
    a = math.atan2(0.6, 0.8)
    body = ortho_view(a) + '<DirectionalLight direction="-0.6 0 0.8"/>' + plane(shininess)
    value, _ = centre(body, kernel)
    assert_allclose(value, spec * OS, rtol=0, atol=1e-6)


@pytest.mark.parametrize("kernel", KERNELS)
def test_shininess_zero_gives_full_specular_everywhere_lit(kernel):
    """0⁰ = 1 means (N⊙H)^0 = 1 for every H: I = OD·(N·L) + OS."""
    body = ortho_view(0.4) + '<DirectionalLight direction="0.3 -0.2 -1"/>' + plane(0.0)
    value, _ = centre(body, kernel)
    L = -np.array([0.3, -0.2, -1.0]) / np.linalg.norm([0.3, -0.2, -1.0])
    assert_allclose(value, OD * L[2] + OS, rtol=0, atol=1e-6)


# -- grazing angles ---------------------------------------------------------------------------

@pytest.mark.parametrize("kernel", KERNELS)
@pytest.mark.parametrize("degrees", [80.0, 89.0, 89.9, 89.999])
def test_grazing_light(kernel, degrees):
    """Light at θ from the normal: I = OD·cos θ + OS·(N·H)^25.6, H from L and V = +z."""
    t = math.radians(degrees)
    L = np.array([math.sin(t), 0.0, math.cos(t)])
    body = (ortho_view() + f'<DirectionalLight direction="{-float(L[0])!r} 0 {-float(L[2])!r}"/>'
            + plane())
    value, _ = centre(body, kernel)
    H = (L + [0, 0, 1]) / np.linalg.norm(L + [0, 0, 1])
    assert_allclose(value, OD * L[2] + OS * H[2] ** 25.6, rtol=0, atol=1e-6)


@pytest.mark.parametrize("kernel", KERNELS)
def test_light_exactly_in_the_surface_plane(kernel):
    body = ortho_view() + '<DirectionalLight direction="-1 0 0"/>' + plane()
    value, _ = centre(body, kernel)
    H = np.array([1.0, 0.0, 1.0]) / math.sqrt(2)
    assert_allclose(value, OS * H[2] ** 25.6, rtol=0, atol=1e-6)


@pytest.mark.parametrize("kernel", KERNELS)
@pytest.mark.parametrize("degrees", [85.0, 89.9])
def test_grazing_view(kernel, degrees):
    """The camera at θ from the normal, light along the normal: I = OD + OS·(N·H)^25.6."""
    a = math.radians(degrees)
    body = ortho_view(a, 500.0) + '<DirectionalLight direction="0 0 -1"/>' + plane(size=4000)
    value, result = centre(body, kernel)
    V = np.array([math.sin(a), 0.0, math.cos(a)])
    H = (V + [0, 0, 1]) / np.linalg.norm(V + [0, 0, 1])
    assert_allclose(value, OD + OS * H[2] ** 25.6, rtol=0, atol=1e-6)
    assert (result.alpha == 1).all()


# -- lights inside geometry -------------------------------------------------------------------

SPHERE = (f'<Shape><Appearance><Material diffuseColor="{OD[0]} {OD[1]} {OD[2]}" '
          f'specularColor="{OS[0]} {OS[1]} {OS[2]}" ambientIntensity="0.5"/></Appearance>'
          "<Sphere/></Shape>")


@pytest.mark.parametrize("kernel", KERNELS)
def test_point_light_inside_a_closed_sphere_lights_only_ambient_outside(kernel):
    """L points inward (N·L < 0, N·H ≤ 0) on the outside: only Ia·OD·Oa remains."""
    body = ('<NavigationInfo headlight="false"/>'
            '<PointLight location="0 0 0" ambientIntensity="0.3"/>' + SPHERE)
    result = x3dtrace.loads(x3d(body)).render_result(33, 33, spp=1, kernel=kernel)
    seen = result.alpha == 1
    assert seen.sum() > 30
    assert_allclose(result.color[seen], np.broadcast_to(0.3 * OD * 0.5, (seen.sum(), 3)),
                    rtol=0, atol=1e-6)


@pytest.mark.parametrize("kernel", KERNELS)
def test_shadowing_light_inside_a_closed_sphere(kernel):
    """shadows TRUE: the sphere occludes its own light; values stay defined and no
    brighter than without shadows."""
    body = ('<NavigationInfo headlight="false"/><PointLight location="0 0.2 0" shadows="true"'
            ' ambientIntensity="0.3"/>' + SPHERE +
            f'<Transform translation="0 -1.5 0" rotation="1 0 0 -1.5707963267948966">'
            f"{plane(size=8)}</Transform>")
    lit = x3dtrace.loads(x3d(body)).render_result(33, 33, spp=1, kernel=kernel,
                                                  shadows="none").color
    shadowed = x3dtrace.loads(x3d(body)).render_result(33, 33, spp=1, kernel=kernel).color
    assert np.all(np.isfinite(shadowed))
    assert np.all(shadowed <= lit + 1e-6)
    assert (shadowed < lit - 1e-3).any()        # the floor under the sphere is in shadow


@pytest.mark.parametrize("kernel", KERNELS)
def test_light_exactly_on_the_surface(kernel):
    """dL = 0 at the lit point: L is undefined there; the value must still be finite."""
    body = (ortho_view() + '<PointLight location="0 0 0" attenuation="0 0 1"/>' + plane())
    centre(body, kernel)


# -- attenuation and intensity ----------------------------------------------------------------

@pytest.mark.parametrize("kernel", KERNELS)
@pytest.mark.parametrize("attenuation, factor", [
    ("0 0 0", 1.0),                  # 1/max(0, 1): no attenuation at all
    ("1 0 0", 1.0),
    ("0 1 0", 1 / 5),                # dL = 5
    ("0 0 1", 1 / 25),
    ("0.5 0.1 0", 1.0),              # 0.5 + 0.5 = 1
    ("0.2 0.1 0", 1.0),              # 0.7 < 1 → max(·, 1)
    ("-1 0 0", 1.0),                 # negative coefficients count as 0 (flatten)
])
def test_attenuation(kernel, attenuation, factor):
    """PointLight 5 above the plane's centre: N·L = 1, H = N, I = att·(OD + OS)."""
    body = ortho_view() + f'<PointLight location="0 0 5" attenuation="{attenuation}"/>' + plane()
    value, _ = centre(body, kernel)
    assert_allclose(value, factor * (OD + OS), rtol=0, atol=1e-6)


@pytest.mark.parametrize("kernel", KERNELS)
@pytest.mark.parametrize("intensity", [0.0, 1.0, 2.5, 1e6])
def test_intensity_above_one_is_linear_and_unclamped(kernel, intensity):
    """X3D 4 allows intensity > 1: I = intensity·(OD·N·L + OS·(N·H)^25.6), linear output
    unclamped (docs/computing.md), 8-bit output clamped."""
    body = ortho_view() + f'<DirectionalLight direction="0 0 -1" intensity="{intensity}"/>' + \
        plane()
    value, result = centre(body, kernel)
    assert_allclose(value, intensity * (OD + OS), rtol=1e-6, atol=1e-6)
    expected_8bit = np.round(np.clip(intensity * (OD + OS), 0, 1) * 255)
    assert np.array_equal(x3dtrace.to_8bit(result.color)[4, 4], expected_8bit)


def test_negative_intensity_is_an_error():
    body = ortho_view() + '<DirectionalLight intensity="-1"/>' + plane()
    with pytest.raises(X3DError, match=r"DirectionalLight\.intensity: intensity must be ≥ 0"):
        x3dtrace.loads(x3d(body)).render(8, 8)


def test_huge_intensities_give_a_clear_error_or_a_finite_image():
    body = (ortho_view() + '<DirectionalLight direction="0 0 -1" intensity="3e38"/>' * 2
            + plane())
    try:
        image = x3dtrace.loads(x3d(body)).render(9, 9)
    except X3DError as exc:
        assert "internal error" not in str(exc)
    else:
        assert np.all(np.isfinite(image))


# -- spot lights ------------------------------------------------------------------------------

@pytest.mark.parametrize("kernel", KERNELS)
@pytest.mark.parametrize("beam, cutoff, factor", [
    (0.5, 0.5, 1.0),                 # no ramp: inside the cone = 1
    (0.8, 0.5, 1.0),                 # beamWidth > cutOffAngle → beamWidth = cutOffAngle
    (0.0, 0.5, None),                # a pure ramp
    (0.0, 0.0, 0.0),                 # cutOffAngle 0: nothing lit
])
def test_spot_light_degenerate_cones(kernel, beam, cutoff, factor):
    """A SpotLight 5 above the centre, pointing down: the centre is on the axis
    (angle 0), so spot = 1 unless the cone is empty (angle ≥ cutOffAngle → 0)."""
    body = (ortho_view() + f'<SpotLight location="0 0 5" direction="0 0 -1" beamWidth="{beam}"'
            f' cutOffAngle="{cutoff}"/>' + plane())
    value, _ = centre(body, kernel)
    expected = (1.0 if factor is None else factor) * (OD + OS)
    assert_allclose(value, expected, rtol=0, atol=1e-6)


@pytest.mark.parametrize("kernel", KERNELS)
def test_radius_zero_lights_nothing_away_from_the_light(kernel):
    body = ortho_view() + '<PointLight location="0 0 5" radius="0"/>' + plane(emissive=(0.1, 0,
                                                                                       0))
    value, _ = centre(body, kernel)
    assert_allclose(value, [0.1, 0, 0], rtol=0, atol=1e-6)
