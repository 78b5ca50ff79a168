"""LocalFog (ISO/IEC 19775-1 24.4.3): fog on the geometry of its group only, with the
Fog formula of X3D-NOTES 1.1 (LINEAR f0 = (vis − d)/vis), instead of the bound Fog."""

import numpy as np
from numpy.testing import assert_allclose

import x3dtrace
from tests.conftest import x3d

# Two unlit quads facing the camera at z = 0 (distance 10): red on the left, green right.
QUAD = ('<Transform translation="{x} 0 0"><Shape><Appearance><Material diffuseColor="0 0 0" '
        'emissiveColor="{c}"/></Appearance><IndexedFaceSet coordIndex="0 1 2 3 -1">'
        '<Coordinate point="-1 -1 0 1 -1 0 1 1 0 -1 1 0"/></IndexedFaceSet></Shape>'
        '</Transform>')
SETUP = '<Viewpoint position="0 0 10"/><NavigationInfo headlight="false"/>'


def render(body):
    return x3dtrace.loads(x3d(SETUP + body)).render(64, 32)


def linear_fog(colour, fog_colour, distance, vis):
    f0 = max((vis - distance) / vis, 0.0)
    return np.array(fog_colour) * (1 - f0) + f0 * np.array(colour)


def test_local_fog_fogs_its_group_only():
    left = QUAD.format(x=-1.5, c="1 0 0")
    right = QUAD.format(x=1.5, c="0 1 0")
    image = render(f'<Group><LocalFog color="0 0 1" visibilityRange="20"/>{left}</Group>{right}')
    # The quads' centres at x = ∓1.5 fall on pixel columns 32 ∓ 1.5/8.28·32 ≈ 26 and 38
    # (the 64×32 view spans 2·10·tan(π/8)·2 = 16.6 units across at z = 0).
    rows, cols = 16, (26, 38)
    plain = render(left + right)
    assert_allclose(image[rows, cols[1]], plain[rows, cols[1]], rtol=0, atol=0)   # not fogged
    assert image[rows, cols[0], 2] > 0.4 and image[rows, cols[0], 0] < 0.6           # fogged blue


def test_local_fog_value_matches_the_formula():
    body = ('<Group><LocalFog color="0 0 1" visibilityRange="20"/>'
            + QUAD.format(x=0, c="1 0 0") + '</Group>')
    image = x3dtrace.loads(x3d(SETUP + body)).render(33, 33)
    # The centre pixel's ray hits (0, 0, 0) at distance 10 from the eye.
    assert_allclose(image[16, 16], linear_fog([1, 0, 0], [0, 0, 1], 10.0, 20.0), atol=1e-6)


def test_local_fog_overrides_the_bound_fog_and_zero_range_disables():
    quad = QUAD.format(x=0, c="1 0 0")
    bound = '<Fog color="0 1 0" visibilityRange="40"/>'
    with_bound = x3dtrace.loads(x3d(SETUP + bound + quad)).render(33, 33)[16, 16]
    assert_allclose(with_bound, linear_fog([1, 0, 0], [0, 1, 0], 10.0, 40.0), atol=1e-6)
    local = x3dtrace.loads(x3d(SETUP + bound + '<Group><LocalFog color="0 0 1" '
                               'visibilityRange="20"/>' + quad + '</Group>')).render(33, 33)
    assert_allclose(local[16, 16], linear_fog([1, 0, 0], [0, 0, 1], 10.0, 20.0), atol=1e-6)
    off = x3dtrace.loads(x3d(SETUP + bound + '<Group><LocalFog visibilityRange="0"/>' + quad
                             + '</Group>')).render(33, 33)
    assert_allclose(off[16, 16], [1, 0, 0], atol=1e-6)          # a LocalFog of range 0: none
