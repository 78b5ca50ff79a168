"""TextureCoordinateGenerator (ISO/IEC 19775-1 18.4.8): COORD from the local vertex
coordinates, the camera-space modes per hit.  References: the same image drawn with
explicit TextureCoordinates holding what the mode must generate, and the sphere-map
formula of the standard (OpenGL's GL_SPHERE_MAP) evaluated here."""

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

import x3dtrace
from tests.conftest import x3d
from tests.features.test_textures import checker4

CHECKER = f'<PixelTexture image="4 4 1 {checker4("0xFF", "0x00", "0x00", "0xFF")}"/>'


def quad(texcoord, z=0.0, texture=CHECKER, viewpoint='<Viewpoint position="0 0 2.414213562373095"/>'):
    return x3d(f'{viewpoint}<NavigationInfo headlight="false"/>'
               '<Shape><IndexedFaceSet coordIndex="0 1 2 3 -1">'
               f'<Coordinate point="-1 -1 {z} 1 -1 {z} 1 1 {z} -1 1 {z}"/>{texcoord}'
               f'</IndexedFaceSet><Appearance>{texture}</Appearance></Shape>')


def test_coord_mode_equals_the_vertex_coordinates_as_texcoords():
    generated = x3dtrace.loads(quad('<TextureCoordinateGenerator mode="COORD"/>')).render(64, 64)
    explicit = x3dtrace.loads(quad('<TextureCoordinate point="-1 -1 1 -1 1 1 -1 1"/>')).render(64, 64)
    assert_allclose(generated, explicit, rtol=0, atol=0)
    default = x3dtrace.loads(quad("")).render(64, 64)
    assert not np.allclose(generated, default)        # (-1..1 repeats the checker twice)


def test_camera_space_position_follows_the_camera():
    # Camera at the origin looking down −z: camera space is world space, so the
    # generated (x, y) at the quad (z = −2.414…) equal its vertices' x and y.
    at_origin = '<Viewpoint position="0 0 0"/>'
    generated = x3dtrace.loads(quad('<TextureCoordinateGenerator mode="CAMERASPACEPOSITION"/>',
                                    z=-2.414213562373095, viewpoint=at_origin)).render(64, 64)
    explicit = x3dtrace.loads(quad('<TextureCoordinate point="-1 -1 1 -1 1 1 -1 1"/>',
                                   z=-2.414213562373095, viewpoint=at_origin)).render(64, 64)
    assert_allclose(generated, explicit, atol=1e-6)


def test_sphere_mode_is_the_sphere_map_of_the_reflected_view():
    # A 2×1 grey ramp, clamped: value(s) = clip((s − 1/4)/(1/2), 0, 1) under bilinear.
    ramp = '<PixelTexture image="2 1 1 0x00 0xFF" repeatS="false" repeatT="false"/>'
    image = x3dtrace.loads(quad('<TextureCoordinateGenerator mode="SPHERE"/>',
                                texture=ramp)).render(65, 65)
    eye_distance = 2.414213562373095
    for px in (32, 40, 50, 60):
        # The pixel centre's point on the quad and the unit view vector in camera space.
        x = ((px + 0.5) / 65) * 2 - 1
        v = np.array([x, 0.0, -eye_distance])
        v /= np.linalg.norm(v)
        n = np.array([0.0, 0.0, 1.0])
        r = v - 2 * n.dot(v) * n
        m = 2 * math.sqrt(r[0] ** 2 + r[1] ** 2 + (r[2] + 1) ** 2)
        s = r[0] / m + 0.5
        expected = min(max((s - 0.25) / 0.5, 0.0), 1.0)
        assert_allclose(image[32, px], [expected] * 3, atol=2e-6), px


def test_unsupported_mode_warns_and_uses_the_default_mapping():
    with pytest.warns(x3dtrace.X3DWarning, match="mode 'NOISE' is not drawn"):
        image = x3dtrace.loads(quad('<TextureCoordinateGenerator mode="NOISE"/>')).render(32, 32)
    assert_allclose(image, x3dtrace.loads(quad("")).render(32, 32), rtol=0, atol=0)
