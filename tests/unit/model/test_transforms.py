"""Transforms and the normal matrix (X3D-NOTES section 3; the seed's normal slide)."""

import math

import numpy as np
from numpy.testing import assert_allclose

from x3dtrace.model import transforms as tf


def test_seed_normal_under_scale():
    """Seed deck, "Escala nas Normais": S = diag(2, 1, 1) maps (1, 1, 0) to (0.447, 0.894, 0)."""
    n = tf.unitize(tf.normal_matrix(np.diag([2.0, 1.0, 1.0])) @ np.array([1.0, 1.0, 0.0]))
    assert_allclose(n, [1 / math.sqrt(5), 2 / math.sqrt(5), 0.0], atol=1e-12)
    assert_allclose(n, [0.447, 0.894, 0.0], atol=5e-4)


def test_normal_matrix_is_inverse_transpose_up_to_a_positive_factor():
    rng = np.random.default_rng(1)
    for _ in range(20):
        m = rng.normal(size=(3, 3))
        a = tf.unitize(tf.normal_matrix(m) @ np.array([0.3, -0.5, 0.8]))
        b = tf.unitize(np.linalg.inv(m).T @ np.array([0.3, -0.5, 0.8]))
        assert_allclose(a, b, atol=1e-9)


def test_singular_scale_gives_finite_normals():
    """scale 0 on y: the cofactor matrix still maps the face normal ±y to ±y."""
    m = np.diag([1.0, 0.0, 1.0])
    n = tf.normal_matrix(m) @ np.array([0.0, 1.0, 0.0])
    assert np.all(np.isfinite(n))
    assert_allclose(tf.unitize(n), [0.0, 1.0, 0.0])
    assert np.all(np.isfinite(tf.unitize(tf.normal_matrix(m) @ np.array([1.0, 0.0, 0.0]))))


def test_mirror_keeps_outward_normals_outward():
    """Under scale (−1, 1, 1) the outward normal at (1, 0, 0) becomes (−1, 0, 0): still outward."""
    m = np.diag([-1.0, 1.0, 1.0])
    assert_allclose(tf.unitize(tf.normal_matrix(m) @ np.array([1.0, 0.0, 0.0])), [-1.0, 0, 0])


def test_transform_formula_with_center_and_scale_orientation():
    """P' = T·C·R·SR·S·SR⁻¹·C⁻¹·P, checked on a point by composing the factors by hand."""
    t, c = np.array([1.0, 2.0, 3.0]), np.array([0.5, -1.0, 0.0])
    r, sr, s = (0, 1, 0, 0.7), (1, 0, 0, 0.4), np.array([2.0, 0.5, 1.5])
    m = tf.transform_matrix(t, r, s, sr, c)
    p = np.array([0.3, 0.2, -0.4])
    R, SR = tf.rotation_matrix(r), tf.rotation_matrix(sr)
    expected = t + c + R @ (SR @ (s * (SR.T @ (p - c))))
    assert_allclose(tf.apply_points(m, p[None])[0], expected, atol=1e-12)


def test_rotation_right_handed_and_zero_axis():
    assert_allclose(tf.rotation_matrix((0, 0, 1, math.pi / 2)) @ [1.0, 0, 0], [0, 1.0, 0],
                    atol=1e-12)
    assert_allclose(tf.rotation_matrix((0, 0, 0, 1.0)), np.eye(3))
    # A non-unit axis is normalised.
    assert_allclose(tf.rotation_matrix((0, 0, 5, math.pi / 2)) @ [1.0, 0, 0], [0, 1.0, 0],
                    atol=1e-12)
