"""Tests of scenes/toy.x3d with the x3dtrace pytest plugin (docs/testing.md).

    pytest                      # compare each render with its reference in refs/
    pytest --x3d-update-refs    # (re)write the references from the renders
"""

import numpy as np

from x3dtrace.testing import assert_field, assert_pixel, assert_render_matches

SCENE = "../scenes/toy.x3d"            # relative to this file, as the references are


def test_front_view():
    assert_render_matches(SCENE, "refs/front.png", size=(64, 48))


def test_the_box_turns(x3d_scene):
    scene = x3d_scene(SCENE)                   # load once, test several times
    assert_field(scene, "box.rotation", 0.5, (0, 1, 0, np.pi / 4), atol=1e-6)
    assert_render_matches(scene, "refs/front-0.5s.png", size=(64, 48), time=0.5,
                          tolerance=2, max_fraction=0.001)


def test_sky_and_ball(x3d_scene, x3d_render):
    image = x3d_render(SCENE, size=(64, 48), viewpoint="top")     # (48, 64, 3) linear
    np.testing.assert_allclose(image[0, 0], (0.2, 0.3, 0.5), atol=1e-6)   # skyColor
    assert_pixel(x3d_scene(SCENE), (0, 0), (51, 77, 128), size=(64, 48))  # the same, 8-bit
