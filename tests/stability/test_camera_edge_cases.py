"""Camera edge cases: extreme fields of view, the camera inside an object, grazing rays.

References: the seed cube's front-face centre is (168, 168, 15) (README, from
the X3D lighting equation; tests/reference/test_seed_cube.py), and the centre
ray of an odd-sized image is the view axis whatever the field of view
(X3D-NOTES section 4), so it must stay so at fieldOfView 1e-4 and 3.14; a
plane lit by a directional light with specular 0 has the single exact colour
OD·(N·L) at every point, shadow rays or not, so any other value is acne.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

import x3dtrace
from tests.conftest import SCENES, x3d
from x3dtrace import X3DError

CUBE_BODY = (SCENES / "cube.x3d").read_text().split("<Scene>")[1].split("</Scene>")[0]


def cube_with_fov(fov) -> str:
    return x3d(CUBE_BODY.replace('<Viewpoint position="0 0 10"/>',
                                 f'<Viewpoint position="0 0 10" fieldOfView="{fov!r}"/>'))


def test_cube_body_has_the_viewpoint_to_edit():
    assert '<Viewpoint position="0 0 10"/>' in CUBE_BODY


# -- field of view ----------------------------------------------------------------------------

def test_narrow_field_of_view_sees_the_face_centre_everywhere():
    """fieldOfView 1e-4 spans 1e-3 units of the front face: every pixel is the centre's
    colour, the specular term changing by far less than a level."""
    image = x3dtrace.to_8bit(x3dtrace.loads(cube_with_fov(1e-4)).render(33, 25, spp=4))
    assert (image.reshape(-1, 3) == (168, 168, 15)).all()


@pytest.mark.parametrize("fov", [3.0, 3.14, math.pi - 1e-6])
def test_wide_field_of_view_keeps_the_centre_ray(fov):
    result = x3dtrace.loads(cube_with_fov(fov)).render_result(201, 151, spp=1)
    assert np.all(np.isfinite(result.color))
    assert tuple(x3dtrace.to_8bit(result.color)[75, 100]) == (168, 168, 15)
    # The cube (2 units at 10) covers a few pixels only, tan(fov/2) being ≥ 14.
    assert 0 < (result.alpha > 0).sum() < 100


def test_wide_field_of_view_sees_what_is_beside_the_camera():
    """fov 3.14 sees ±89.9° (on the smaller side): a box at 80° off-axis is in view."""
    body = ('<Viewpoint position="0 0 0" fieldOfView="3.14"/>'
            '<Transform translation="0 5.67 -1"><Shape><Appearance><Material/></Appearance>'
            "<Box/></Shape></Transform>")
    result = x3dtrace.loads(x3d(body)).render_result(101, 101, spp=1)
    assert result.alpha[:50].sum() > 0 and result.alpha[51:].sum() == 0


@pytest.mark.parametrize("fov", [0.0, -0.1, math.pi, 4.0])
def test_field_of_view_out_of_range_is_an_error(fov):
    with pytest.raises(X3DError, match=r"Viewpoint\.fieldOfView: fieldOfView must be in \(0, π\)"):
        x3dtrace.loads(cube_with_fov(fov)).render(8, 8)


# -- the camera inside an object ------------------------------------------------------------------

OUTSIDE = ('<Background skyColor="0 0 1"/><NavigationInfo headlight="false"/>'
           '<DirectionalLight direction="0 0 -1"/>'
           '<Transform translation="0 0 -10"><Shape><Appearance><Material diffuseColor="1 0 0"'
           ' ambientIntensity="0"/></Appearance><Box size="4 4 1"/></Shape></Transform>')
ENCLOSURES = {
    "Sphere": '<Sphere radius="3" solid="{solid}"/>',
    "Cylinder": '<Cylinder radius="3" height="6" solid="{solid}"/>',
    "Box": '<Box size="6 6 6" solid="{solid}"/>',
    "IndexedFaceSet": ('<IndexedFaceSet solid="{solid}" coordIndex="0 1 2 3 -1 7 6 5 4 -1 0 4 5 1'
                       ' -1 1 5 6 2 -1 2 6 7 3 -1 3 7 4 0 -1"><Coordinate point="-3 -3 3 3 -3 3 '
                       '3 3 3 -3 3 3 -3 -3 -3 3 -3 -3 3 3 -3 -3 3 -3"/></IndexedFaceSet>'),
}


def inside(geometry: str, solid: str):
    body = ('<Viewpoint position="0 0 0" fieldOfView="1.2"/>' + OUTSIDE
            + '<Shape><Appearance><Material diffuseColor="0 1 0" emissiveColor="0 0.5 0"/>'
            + f"</Appearance>{geometry.format(solid=solid)}</Shape>")
    result = x3dtrace.loads(x3d(body)).render_result(41, 41, spp=1, tessellation=32)
    assert np.all(np.isfinite(result.color))
    return result


@pytest.mark.parametrize("name", list(ENCLOSURES))
def test_inside_a_solid_shape_the_outside_world_shows(name):
    """solid TRUE: the enclosure's faces all face away, are culled, and the red box
    and the blue sky beyond are seen as if it were not there."""
    result = inside(ENCLOSURES[name], "true")
    c = result.color
    assert_allclose(c[20, 20], [1, 0, 0], rtol=0, atol=1e-6)          # the box, lit head-on
    assert_allclose(c[0, 0], [0, 0, 1], rtol=0, atol=1e-6)            # the sky
    assert not (np.abs(c[..., 1]) > 1e-6).any()                        # no green anywhere


@pytest.mark.parametrize("name", list(ENCLOSURES))
def test_inside_a_two_sided_shape_the_inside_shows(name):
    """solid FALSE: the inner faces are drawn (lit on the side facing the viewer)."""
    result = inside(ENCLOSURES[name], "false")
    assert (result.alpha == 1).all()
    assert (result.color[..., 1] >= 0.5 - 1e-6).all()                  # emissive green
    assert (result.color[..., 0] < 1e-6).all()                         # nothing red


# -- grazing rays on a large plane ---------------------------------------------------------------

OD = np.array([0.3, 0.6, 0.45])


@pytest.mark.parametrize("shadows", ["false", "true"])
@pytest.mark.parametrize("offset", [0.0, 1e5], ids=["at origin", "at 1e5"])
def test_huge_plane_at_grazing_angles_is_clean(shadows, offset):
    """A 1e4 × 1e4 plane seen from 1 unit above, looking at the horizon: every column
    is sky above and plane below (monotone, no holes), and every plane pixel has the
    exact colour OD·(N·L) (no acne, with or without shadow rays)."""
    ox = offset
    L = np.array([0.2, 1.0, 0.3]) / np.linalg.norm([0.2, 1.0, 0.3])
    lx, ly, lz = (float(-v) for v in L)
    body = (f'<Viewpoint position="{ox!r} 1 {ox!r}" orientation="1 0 0 -0.05" fieldOfView="0.8"/>'
            '<NavigationInfo headlight="false"/><Background skyColor="0 0 1"/>'
            f'<DirectionalLight direction="{lx!r} {ly!r} {lz!r}" shadows="{shadows}"/>'
            f'<Transform translation="{ox!r} 0 {ox!r}"><Shape><Appearance><Material '
            f'diffuseColor="{OD[0]} {OD[1]} {OD[2]}" ambientIntensity="0"/></Appearance>'
            '<IndexedFaceSet solid="false" coordIndex="0 1 2 3 -1"><Coordinate point="-5000 0 '
            '-5000 -5000 0 5000 5000 0 5000 5000 0 -5000"/></IndexedFaceSet></Shape></Transform>')
    result = x3dtrace.loads(x3d(body)).render_result(161, 121, spp=1)
    alpha, color = result.alpha, result.color
    assert 0.2 < alpha.mean() < 0.8                                    # a real horizon
    # Monotone: in every column the plane, once reached going down, stays.
    assert (np.diff(alpha, axis=0) >= 0).all(), "holes or specks in the plane"
    hit = alpha == 1
    assert_allclose(color[hit], np.broadcast_to(OD * L[1], (hit.sum(), 3)), rtol=0, atol=1e-6)
    assert_allclose(color[~hit], np.broadcast_to([0, 0, 1], ((~hit).sum(), 3)), rtol=0,
                    atol=1e-6)
