"""Back faces of two-sided geometry: X3D 4 Appearance.backMaterial and TwoSidedMaterial
(ISO/IEC 19775-1 12.4.2, 12.4.9).  Reference: the headlight along the view axis gives
N·L = N·H = 1 on a face-on quad, so I = OE + IL·(Ia·OD·Oa + OD + OS) (X3D-NOTES 1.1)
with the face's own material."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

import x3dtrace
from tests.conftest import x3d

FRONT = '<Viewpoint position="0 0 3"/>'
BACK = '<Viewpoint position="0 0 -3" orientation="0 1 0 3.141592653589793"/>'


def quad(appearance, viewpoint):
    return x3d(f'{viewpoint}<Shape><Appearance>{appearance}</Appearance>'
               '<IndexedFaceSet solid="false" coordIndex="0 1 2 3 -1">'
               '<Coordinate point="-1 -1 0 1 -1 0 1 1 0 -1 1 0"/></IndexedFaceSet></Shape>',
               version="4.0")


def centre(appearance, viewpoint):
    return x3dtrace.loads(quad(appearance, viewpoint)).render(33, 33)[16, 16]


def lit(diffuse, emissive=(0, 0, 0), specular=(0, 0, 0)):
    """Headlight (intensity 1, ambientIntensity 0) face-on: OE + OD + OS."""
    return np.array(emissive) + np.array(diffuse) + np.array(specular)


def test_back_material_on_the_back_face_only():
    app = ('<Material diffuseColor="1 0 0"/>'
           '<Material containerField="backMaterial" diffuseColor="0 0 1" emissiveColor="0 0.2 0"/>')
    assert_allclose(centre(app, FRONT), lit([1, 0, 0]), atol=1e-6)
    assert_allclose(centre(app, BACK), lit([0, 0, 1], emissive=(0, 0.2, 0)), atol=1e-6)
    # Without a backMaterial the back face uses the front material (turned normal).
    assert_allclose(centre('<Material diffuseColor="1 0 0"/>', BACK), lit([1, 0, 0]), atol=1e-6)


@pytest.mark.parametrize("separate", [True, False])
def test_two_sided_material(separate):
    app = (f'<TwoSidedMaterial separateBackColor="{str(separate).lower()}" '
           'diffuseColor="0.9 0.5 0.1" backDiffuseColor="0.1 0.6 0.3" '
           'backTransparency="0" specularColor="0 0 0" backSpecularColor="0.2 0.2 0.2"/>')
    assert_allclose(centre(app, FRONT), lit([0.9, 0.5, 0.1]), atol=1e-6)
    expected = lit([0.1, 0.6, 0.3], specular=(0.2, 0.2, 0.2)) if separate else \
        lit([0.9, 0.5, 0.1])
    assert_allclose(centre(app, BACK), expected, atol=1e-6)


def test_translucent_back_makes_the_shape_translucent():
    # A transparent back face lets the background (red) through from behind only.
    app = ('<Material diffuseColor="0 1 0"/>'
           '<Material containerField="backMaterial" diffuseColor="0 1 0" transparency="1"/>')
    sky = '<Background skyColor="1 0 0"/>'
    front = x3dtrace.loads(quad(app, FRONT + sky)).render(33, 33)[16, 16]
    back = x3dtrace.loads(quad(app, BACK + sky)).render(33, 33)[16, 16]
    assert_allclose(front, [0, 1, 0], atol=1e-6)
    assert_allclose(back, [1, 0, 0], atol=1e-6)
