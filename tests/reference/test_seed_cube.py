"""The course seed's worked example: what colour is the cube's front-face centre?

Reference: ../shared/seed/lighting-and-animation-review.md, "Qual a cor do
pixel?", recomputed here from the X3D lighting equation (X3D-NOTES 1.1) with
exact N·H instead of the deck's rounded 0.9.
"""

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

import x3dtrace
from tests.conftest import SCENES


def expected_front_centre():
    """I = OD·I·(N·L) + OS·I·(N·H)^(128·shininess) with the seed's values."""
    N = np.array([0.0, 0.0, 1.0])
    L = -np.array([0.0, -0.8, -0.6])                  # −direction
    V = np.array([0.0, 0.0, 1.0])                     # the centre ray looks straight down −Z
    H = (L + V) / np.linalg.norm(L + V)
    diffuse = np.array([1.0, 1.0, 0.0]) * max(N @ L, 0.0)
    specular = np.array([1.0, 1.0, 1.0]) * max(N @ H, 0.0) ** (128 * 0.2)
    return diffuse + specular


def test_expected_value_matches_the_deck():
    value = expected_front_centre()
    assert_allclose(value, [0.6575, 0.6575, 0.0575], atol=1e-4)   # deck: (0.67, 0.67, 0.07)
    assert tuple(np.round(value * 255).astype(int)) == (168, 168, 15)
    assert math.isclose(0.8944271909999159 ** 25.6, value[2], rel_tol=1e-12)


@pytest.mark.parametrize("size", [(151, 101), (641, 481)])
def test_cube_front_face_centre(size):
    """Odd sizes put a pixel centre exactly on the face centre (spp 1)."""
    w, h = size
    image = x3dtrace.load(SCENES / "cube.x3d").render(w, h, spp=1)
    assert image.shape == (h, w, 3) and image.dtype == np.float32
    centre = image[h // 2, w // 2]
    assert_allclose(centre, expected_front_centre(), atol=1e-6)
    assert tuple(x3dtrace.to_8bit(image)[h // 2, w // 2]) == (168, 168, 15)
