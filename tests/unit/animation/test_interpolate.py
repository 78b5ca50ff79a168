"""Interpolators (x3dtrace.animation.interpolate) against X3D-NOTES.md section 6 and hand-derived values."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.testing import assert_allclose

from x3dtrace.animation import interpolate as I
from x3dtrace.model.errors import GeometryError

EXACT = dict(rtol=0, atol=1e-9)       # values derived exactly by hand
PRINTED = dict(rtol=0, atol=1e-5)     # values from the notes' tables, rounded as printed


def rotate(rot, vec):
    """Rotate vec by the SFRotation rot (Rodrigues) — to compare rotations, not encodings."""
    axis = np.asarray(rot[:3], float)
    axis = axis / np.linalg.norm(axis)
    a = rot[3]
    v = np.asarray(vec, float)
    return (v * math.cos(a) + np.cross(axis, v) * math.sin(a)
            + axis * np.dot(axis, v) * (1 - math.cos(a)))


def assert_same_rotation(r1, r2, atol=1e-9):
    for v in np.eye(3):
        assert_allclose(rotate(r1, v), rotate(r2, v), rtol=0, atol=atol)


def assert_unit_rotation(r):
    assert np.all(np.isfinite(r))
    assert_allclose(np.linalg.norm(r[:3]), 1.0, rtol=0, atol=1e-12)


# ---------------------------------------------------------------- check_keys


def test_check_keys_accepts_good_fields():
    assert I.check_keys([0, 0.5, 0.5, 1], [1, 2, 3, 4]) == []
    assert I.check_keys([0, 1], [(0, 0, 0), (1, 1, 1)]) == []
    assert I.check_keys([], []) == []


def test_check_keys_rejects_decreasing_keys():
    with pytest.raises(GeometryError) as err:
        I.check_keys([0, 0.7, 0.5, 1], [0, 1, 2, 3])
    assert err.value.field == "key"
    assert "key[2]" in err.value.reason


def test_check_keys_rejects_non_finite_keys():
    with pytest.raises(GeometryError) as err:
        I.check_keys([0, float("nan"), 1], [0, 1, 2])
    assert err.value.field == "key"


def test_check_keys_rejects_too_few_values_and_says_the_counts():
    with pytest.raises(GeometryError) as err:
        I.check_keys([0, 0.5, 1], [0, 1])
    assert err.value.field == "keyValue"
    assert "2 values for 3 keys" in err.value.reason
    with pytest.raises(GeometryError) as err:
        I.check_keys([0, 0.5, 1], [0, 1], per_key=None)
    assert err.value.field == "keyValue"


def test_check_keys_reports_extra_values_as_warnings():
    warnings = I.check_keys([0, 1], [0, 1, 2])
    assert len(warnings) == 1 and "3 values for 2 keys" in warnings[0]
    # multi-value node: 7 values for 3 keys -> 2 per key, 1 ignored
    warnings = I.check_keys([0, 0.5, 1], np.zeros((7, 3)), per_key=None)
    assert len(warnings) == 1 and "2 per key" in warnings[0]
    assert I.check_keys([0, 1], np.zeros((6, 3)), per_key=None) == []
    assert len(I.check_keys([], [1, 2])) == 1


# ---------------------------------------------------------------- key search


def test_find_segment_duplicate_key_later_value_wins():
    # at f = 0.5 the upper-bound search lands in the interval that starts at key[2]
    i0, i1, u = I.find_segment([0, 0.5, 0.5, 1], 0.5)
    assert (int(i0), int(i1), float(u)) == (2, 3, 0.0)


def test_find_segment_clamps_and_interval_mode():
    k = [0.2, 0.4, 0.8]
    i0, i1, u = I.find_segment(k, [-1.0, 0.2, 0.3, 0.8, 5.0])
    assert i0.tolist() == [0, 0, 0, 2, 2]
    assert i1.tolist() == [0, 0, 1, 2, 2]
    assert_allclose(u, [0, 0, 0.5, 0, 0], **EXACT)
    i0, i1, u = I.find_segment(k, [-1.0, 5.0], interval=True)
    assert i0.tolist() == [0, 1] and i1.tolist() == [1, 2]
    assert_allclose(u, [0, 1], **EXACT)


# ---------------------------------------------------------------- linear


ALL_INTERPOLATORS = [
    I.scalar_interpolator, I.position_interpolator, I.position2d_interpolator,
    I.coordinate_interpolator, I.coordinate2d_interpolator, I.color_interpolator,
    I.orientation_interpolator, I.normal_interpolator, I.spline_position_interpolator,
    I.spline_position2d_interpolator, I.spline_scalar_interpolator,
    I.squad_orientation_interpolator, I.ease_in_ease_out, I.boolean_sequencer,
    I.integer_sequencer,
]


@pytest.mark.parametrize("fn", ALL_INTERPOLATORS, ids=lambda fn: fn.__name__)
def test_no_keys_means_no_event(fn):
    assert fn([], [], 0.5) is None


def test_scalar_lerp_hand_values():
    k, v = [0, 0.25, 1], [10, 20, -10]
    assert I.scalar_interpolator(k, v, 0.125) == pytest.approx(15, abs=1e-12)
    assert I.scalar_interpolator(k, v, 0.625) == pytest.approx(5, abs=1e-12)
    assert isinstance(I.scalar_interpolator(k, v, 0.5), float)


def test_scalar_fraction_outside_keys_clamps():
    k, v = [0.2, 0.8], [1.0, 3.0]
    assert I.scalar_interpolator(k, v, -5.0) == 1.0
    assert I.scalar_interpolator(k, v, 0.0) == 1.0
    assert I.scalar_interpolator(k, v, 1.0) == 3.0
    assert I.scalar_interpolator(k, v, 7.0) == 3.0


def test_single_key_gives_its_value_always():
    for f in (-1.0, 0.0, 0.3, 1.0, 2.0):
        assert I.scalar_interpolator([0.5], [4.0], f) == 4.0
        assert_allclose(I.position_interpolator([0.5], [(1, 2, 3)], f), [1, 2, 3], **EXACT)
        assert_same_rotation(I.orientation_interpolator([0.5], [(0, 1, 0, 1.0)], f),
                             (0, 1, 0, 1.0))


def test_duplicate_keys_make_a_step_and_later_value_wins_at_the_key():
    k, v = [0, 0.5, 0.5, 1], [0.0, 1.0, 2.0, 3.0]
    assert I.scalar_interpolator(k, v, 0.5) == 2.0
    assert I.scalar_interpolator(k, v, 0.25) == pytest.approx(0.5, abs=1e-12)
    assert I.scalar_interpolator(k, v, 0.5 - 1e-12) == pytest.approx(1.0, abs=1e-9)
    assert I.scalar_interpolator(k, v, 0.75) == pytest.approx(2.5, abs=1e-12)
    # at the last key, duplicated: the later (last) value
    assert I.scalar_interpolator([0, 1, 1], [0, 1, 2], 1.0) == 2.0
    # at the first key, duplicated: the standard's f <= key[0] rule gives keyValue[0]
    assert I.scalar_interpolator([0, 0, 1], [5, 6, 7], 0.0) == 5.0


def test_vectorised_fractions():
    k, v = [0, 1], [(0, 0, 0), (2, 4, 6)]
    out = I.position_interpolator(k, v, np.array([0.0, 0.5, 1.0]))
    assert out.shape == (3, 3)
    assert_allclose(out, [[0, 0, 0], [1, 2, 3], [2, 4, 6]], **EXACT)
    s = I.scalar_interpolator([0, 1], [0, 10], np.array([[0.1, 0.2], [0.3, 0.4]]))
    assert s.shape == (2, 2)
    assert_allclose(s, [[1, 2], [3, 4]], **EXACT)


def test_position_and_position2d():
    assert_allclose(I.position_interpolator([0, 0.5, 1], [(0, 0, 0), (1, 0, 0), (1, 1, 0)], 0.75),
                    [1, 0.5, 0], **EXACT)
    out = I.position2d_interpolator([0, 1], [(0, 0), (3, -3)], 1 / 3)
    assert out.shape == (2,)
    assert_allclose(out, [1, -1], **EXACT)


def test_coordinate_interpolators_use_values_per_key():
    # 2 keys x 2 points
    kv = [(0, 0, 0), (1, 1, 1), (2, 0, 0), (3, 3, 3)]
    out = I.coordinate_interpolator([0, 1], kv, 0.5)
    assert out.shape == (2, 3)
    assert_allclose(out, [[1, 0, 0], [2, 2, 2]], **EXACT)
    out = I.coordinate2d_interpolator([0, 1], [(0, 0), (1, 1), (2, 0), (3, 3)], [0.0, 0.5])
    assert out.shape == (2, 2, 2)
    assert_allclose(out[1], [[1, 0], [2, 2]], **EXACT)
    # surplus value ignored (check_keys warns)
    out = I.coordinate_interpolator([0, 1], kv + [(9, 9, 9)], 1.0)
    assert_allclose(out, [[2, 0, 0], [3, 3, 3]], **EXACT)


def test_too_few_values_raise_keyvalue_error():
    for fn, kv in [(I.scalar_interpolator, [1.0]),
                   (I.position_interpolator, [(0, 0, 0)]),
                   (I.orientation_interpolator, [(0, 0, 1, 0)]),
                   (I.spline_position_interpolator, [(0, 0, 0)]),
                   (I.boolean_sequencer, [True])]:
        with pytest.raises(GeometryError) as err:
            fn([0, 1], kv, 0.5)
        assert err.value.field == "keyValue"


# ---------------------------------------------------------------- colour


def test_color_hsv_short_way_round():
    # red (h 0) -> blue (h 2/3): the short way is through magenta (h 5/6)
    assert_allclose(I.color_interpolator([0, 1], [(1, 0, 0), (0, 0, 1)], 0.5), [1, 0, 1], **EXACT)
    # red -> green through yellow (HSV lerp; RGB lerp would give (0.5, 0.5, 0))
    assert_allclose(I.color_interpolator([0, 1], [(1, 0, 0), (0, 1, 0)], 0.5), [1, 1, 0], **EXACT)
    # blue (2/3) -> red (0 = 1): through magenta again
    assert_allclose(I.color_interpolator([0, 1], [(0, 0, 1), (1, 0, 0)], 0.5), [1, 0, 1], **EXACT)


def test_color_complementary_hues_go_the_direct_way():
    # red (h 0) -> cyan (h 0.5), undefined in the standard: h 0 -> 0.5 numerically (X_ITE),
    # so the midpoint is h 0.25 = chartreuse (0.5, 1, 0)
    assert_allclose(I.color_interpolator([0, 1], [(1, 0, 0), (0, 1, 1)], 0.5), [0.5, 1, 0],
                    **EXACT)


def test_color_grey_borrows_hue():
    # red (0,1,1) -> grey (h borrowed 0, s 0, v 0.5): midpoint hsv (0, 0.5, 0.75)
    assert_allclose(I.color_interpolator([0, 1], [(1, 0, 0), (0.5, 0.5, 0.5)], 0.5),
                    [0.75, 0.375, 0.375], **EXACT)
    # black (s 0) -> green keeps the green hue (1/3) while s and v ramp:
    # hsv (1/3, 0.25, 0.25) = rgb (v(1-s), v, v(1-s)); no other hue ever appears
    assert_allclose(I.color_interpolator([0, 1], [(0, 0, 0), (0, 1, 0)], 0.25),
                    [0.1875, 0.25, 0.1875], **EXACT)


def test_color_key_values_exact():
    kv = [(0.1, 0.7, 0.3), (0.9, 0.2, 0.4)]
    assert np.array_equal(I.color_interpolator([0, 1], kv, 0.0), kv[0])
    assert np.array_equal(I.color_interpolator([0, 1], kv, 1.0), kv[1])


@settings(max_examples=200, deadline=None)
@given(st.lists(st.floats(0, 1), min_size=3, max_size=3))
def test_rgb_hsv_round_trip(rgb):
    assert_allclose(I.hsv_to_rgb(I.rgb_to_hsv(rgb)), rgb, rtol=0, atol=1e-12)


# ---------------------------------------------------------------- orientation


def test_orientation_hand_value():
    out = I.orientation_interpolator([0, 1], [(0, 0, 1, 0), (0, 0, 1, math.pi / 2)], 0.5)
    assert_allclose(out, [0, 0, 1, math.pi / 4], **EXACT)


def test_orientation_0_to_5_rad_takes_the_shortest_arc():
    # Notes 6.1: (0 1 0 0) -> (0 1 0 5.0) "goes via 2π": 5.0 rad about Y is the same
    # rotation as 5.0 - 2π = -1.2832 rad, so the shortest arc has its midpoint at
    # -0.6416 rad about Y, not at 2.5 rad.
    kv = [(0, 1, 0, 0), (0, 1, 0, 5.0)]
    mid = I.orientation_interpolator([0, 1], kv, 0.5)
    half = (5.0 - 2 * math.pi) / 2                      # -0.641592...
    assert_same_rotation(mid, (0, 1, 0, half))
    assert_allclose(mid, [0, -1, 0, -half], **EXACT)    # canonical: unit axis, angle in [0, π]
    quarter = I.orientation_interpolator([0, 1], kv, 0.25)
    assert_same_rotation(quarter, (0, 1, 0, half / 2))
    assert_same_rotation(I.orientation_interpolator([0, 1], kv, 1.0), (0, 1, 0, 5.0))


def test_orientation_zero_rotation_output_and_zero_axis_input():
    assert_allclose(I.orientation_interpolator([0, 1], [(0, 1, 0, 0), (1, 0, 0, 0)], 0.3),
                    [0, 0, 1, 0], **EXACT)
    # zero-length axis = identity
    assert_allclose(I.orientation_interpolator([0], [(0, 0, 0, 1.5)], 0.3), [0, 0, 1, 0], **EXACT)
    assert_allclose(I.orientation_interpolator([0, 1], [(0, 0, 0, 3), (0, 0, 2, 1.0)], 0.5),
                    [0, 0, 1, 0.5], **EXACT)


def test_orientation_nearly_identical_keys():
    out = I.orientation_interpolator([0, 1], [(0, 1, 0, 0), (0, 1, 0, 1e-9)], 0.5)
    assert_unit_rotation(out)
    assert_allclose(out, [0, 1, 0, 5e-10], rtol=0, atol=1e-15)
    out = I.orientation_interpolator([0, 1], [(1, 0, 0, 0.7), (1, 0, 1e-9, 0.7)], 0.5)
    assert_unit_rotation(out)
    assert_same_rotation(out, (1, 0, 0, 0.7), atol=1e-8)


def test_orientation_nearly_opposite_quaternions():
    # angle a and a + 2π + ε are (almost) the same rotation but opposite quaternions:
    # the shortest arc stays at that rotation
    kv = [(0, 1, 0, 0.3), (0, 1, 0, 0.3 + 2 * math.pi + 1e-9)]
    for f in (0.0, 0.25, 0.5, 0.75, 1.0):
        out = I.orientation_interpolator([0, 1], kv, f)
        assert_unit_rotation(out)
        assert_same_rotation(out, (0, 1, 0, 0.3), atol=1e-8)


def test_orientation_opposite_orientations_are_finite():
    # rotations π apart (the standard leaves the path undefined)
    out = I.orientation_interpolator([0, 1], [(1, 0, 0, 0), (1, 0, 0, math.pi)], 0.5)
    assert_unit_rotation(out)
    assert_same_rotation(out, (1, 0, 0, math.pi / 2))
    out = I.orientation_interpolator([0, 1], [(0, 0, 1, math.pi / 2), (0, 0, 1, -math.pi / 2)],
                                     np.linspace(0, 1, 11))
    assert np.all(np.isfinite(out))
    assert_allclose(np.linalg.norm(out[:, :3], axis=1), 1.0, rtol=0, atol=1e-12)


@settings(max_examples=200, deadline=None)
@given(st.lists(st.floats(-1, 1), min_size=8, max_size=8), st.floats(0, 1))
def test_quat_slerp_is_unit(raw, u):
    q0, q1 = np.array(raw[:4]), np.array(raw[4:])
    if np.linalg.norm(q0) < 1e-3 or np.linalg.norm(q1) < 1e-3:
        return
    q0, q1 = q0 / np.linalg.norm(q0), q1 / np.linalg.norm(q1)
    q = I.quat_slerp(q0, q1, u)
    assert np.all(np.isfinite(q))
    assert_allclose(np.linalg.norm(q), 1.0, rtol=0, atol=1e-12)


# ---------------------------------------------------------------- normals


def test_normal_slerp():
    kv = [(1, 0, 0), (0, 0, 5), (0, 2, 0), (0, 0, 5)]      # 2 normals per key, unnormalised
    out = I.normal_interpolator([0, 1], kv, 1 / 3)
    assert out.shape == (2, 3)
    # slerp moves at constant angular speed: 30° of the 90° turn
    assert_allclose(out[0], [math.cos(math.pi / 6), math.sin(math.pi / 6), 0], **EXACT)
    assert_allclose(out[1], [0, 0, 1], **EXACT)


def test_normal_antipodal_and_near_identical_are_finite_unit():
    out = I.normal_interpolator([0, 1], [(0, 1, 0), (0, -1, 0)], np.linspace(0, 1, 5))
    assert np.all(np.isfinite(out))
    assert_allclose(np.linalg.norm(out, axis=-1), 1.0, rtol=0, atol=1e-12)
    assert_allclose(out[0, 0], [0, 1, 0], **EXACT)
    assert_allclose(out[-1, 0], [0, -1, 0], **EXACT)
    out = I.normal_interpolator([0, 1], [(0, 1, 0), (1e-10, 1, 0)], 0.5)
    assert_allclose(out, [[5e-11, 1, 0]], rtol=0, atol=1e-15)


# ---------------------------------------------------------------- splines

SEED_KEYS = [0, 0.2, 0.4, 0.6, 0.8, 1]
SEED_VALUES = [(-5, -1, 0), (-3, 1, 0), (-1, -1, 0), (1, 1, 0), (3, -1, 0), (5, 1, 0)]
# X3D-NOTES.md section 6.2 "Worked check" table (uniform keys: spec == seed); exact values
SEED_TABLE = [(0.1, (-4.25, 0, 0)), (0.3, (-2, 0, 0)), (0.45, (-0.5, -0.6875, 0)),
              (0.5, (0, 0, 0)), (0.9, (4.25, 0, 0))]


@pytest.mark.parametrize("simplified", [False, True])
@pytest.mark.parametrize("f, expected", SEED_TABLE)
def test_spline_uniform_keys_table(f, expected, simplified):
    out = I.spline_position_interpolator(SEED_KEYS, SEED_VALUES, f, closed=True,
                                         simplified=simplified)   # closed ignored: v0 != v5
    assert_allclose(out, expected, **EXACT)


# X3D-NOTES.md section 6.2 "Non-uniform example" table (rounded to 5 decimals there)
NONUNIFORM_TABLE = [(0.125, 0.21875, 0.3125), (0.5, 1.62963, 1.74074), (0.75, 2.53704, 2.59259)]


@pytest.mark.parametrize("f, spec, seed", NONUNIFORM_TABLE)
def test_spline_nonuniform_keys_table(f, spec, seed):
    k, v = [0, 0.25, 1], [0, 1, 3]
    assert I.spline_scalar_interpolator(k, v, f) == pytest.approx(spec, abs=1e-5)
    assert I.spline_scalar_interpolator(k, v, f, simplified=True) == pytest.approx(seed, abs=1e-5)
    # same in 2D and 3D
    assert_allclose(I.spline_position2d_interpolator(k, [(x, -x) for x in v], f),
                    [spec, -spec], **PRINTED)
    assert_allclose(I.spline_position_interpolator(k, [(x, 0, 2 * x) for x in v], f),
                    [spec, 0, 2 * spec], **PRINTED)


def test_spline_nonuniform_exact_fractions():
    # hand-derived: T_1 = 1.5, F-_1 = 1.5, F+_1 = 0.5 -> T1_1 = 2.25, T0_1 = 0.75
    k, v = [0, 0.25, 1], [0, 1, 3]
    assert I.spline_scalar_interpolator(k, v, 0.5) == pytest.approx(44 / 27, abs=1e-12)
    assert I.spline_scalar_interpolator(k, v, 0.5, simplified=True) == pytest.approx(
        47 / 27, abs=1e-12)


def test_spline_passes_through_key_values_and_clamps():
    k = [0, 0.1, 0.5, 0.6, 1]
    v = [0.0, 2.0, -1.0, 4.0, 3.0]
    assert_allclose(I.spline_scalar_interpolator(k, v, np.array(k)), v, **EXACT)
    assert I.spline_scalar_interpolator(k, v, -1.0) == 0.0
    assert I.spline_scalar_interpolator(k, v, 2.0) == 3.0


def test_spline_nonuniform_slope_jump_and_no_overshoot():
    # Documented property (notes 6.2 [verify]): with T0 = F+·T the slope dv/df jumps at
    # k = 0.25 from 9 to 1 (seed's form: 6 to 2); on this monotone data neither form
    # leaves [0, 3] and both stay monotone on a dense grid.
    k, v = [0, 0.25, 1], [0, 1, 3]
    f = np.linspace(0, 1, 100001)
    h = 1e-7
    for simplified, (left, right) in [(False, (9, 1)), (True, (6, 2))]:
        y = I.spline_scalar_interpolator(k, v, f, simplified=simplified)
        assert np.all(np.isfinite(y))
        assert y.min() == 0.0 and y.max() == 3.0
        assert np.all(np.diff(y) >= 0)
        at = I.spline_scalar_interpolator(k, v, 0.25, simplified=simplified)
        lo = I.spline_scalar_interpolator(k, v, 0.25 - h, simplified=simplified)
        hi = I.spline_scalar_interpolator(k, v, 0.25 + h, simplified=simplified)
        assert (at - lo) / h == pytest.approx(left, abs=1e-4)
        assert (hi - at) / h == pytest.approx(right, abs=1e-4)


def test_spline_overshoot_short_interval_before_long():
    # keys [0, 0.1, 1], values [0, 1, 11]: T_1 = 5.5; spec T1_1 = F-·T = 1.8·5.5 = 9.9,
    # seed 5.5.  Segment 0 (T0 = 0) is v(s) = h01 + T·h11 = (T - 2) s³ - (T - 3) s²,
    # i.e. a s³ - b s² with (a, b) = (7.9, 6.9) spec, (3.5, 2.5) seed; min -4b³/(27a²).
    # Documented property: both forms undershoot below 0, the spec form about 4x more
    # (F- doubles the tangent where a short interval meets a long one).
    k, v = [0, 0.1, 1], [0, 1, 11]
    f = np.linspace(0, 0.1, 200001)
    spec = I.spline_scalar_interpolator(k, v, f)
    seed = I.spline_scalar_interpolator(k, v, f, simplified=True)
    assert np.all(np.isfinite(spec)) and np.all(np.isfinite(seed))
    assert spec.min() == pytest.approx(-4 * 6.9 ** 3 / (27 * 7.9 ** 2), abs=1e-8)   # -0.77981
    assert seed.min() == pytest.approx(-4 * 2.5 ** 3 / (27 * 3.5 ** 2), abs=1e-8)   # -0.18896
    assert spec.min() < seed.min() < 0


def test_spline_closed():
    # uniform keys, v0 == v4: closed end tangents T0 = T4 = (v1 - v3)/2 = 1
    k = [0, 0.25, 0.5, 0.75, 1]
    v = [0, 1, 0, -1, 0]
    assert I.spline_scalar_interpolator(k, v, 0.125) == pytest.approx(0.5, abs=1e-12)
    assert I.spline_scalar_interpolator(k, v, 0.125, closed=True) == pytest.approx(0.625,
                                                                                  abs=1e-12)
    # last segment: 0.5·(-1) + 0.5·0 + 0.125·T_3 (= 0) - 0.125·T_4 (= 1)
    assert I.spline_scalar_interpolator(k, v, 0.875, closed=True) == pytest.approx(-0.625,
                                                                                  abs=1e-12)
    assert I.spline_scalar_interpolator(k, v, 0.875) == pytest.approx(-0.5, abs=1e-12)
    # closed is ignored when keyVelocity is given
    assert I.spline_scalar_interpolator(k, v, 0.125, closed=True,
                                        key_velocity=[0, 0]) == pytest.approx(0.5, abs=1e-12)


def test_spline_key_velocity_all_keys():
    k, v = [0, 1], [0, 1]
    # T0 = T1 = 1 on a unit step is the straight line
    assert I.spline_scalar_interpolator(k, v, 0.25, key_velocity=[1, 1]) == pytest.approx(0.25)
    assert I.spline_scalar_interpolator(k, v, 0.5, key_velocity=[2, 0]) == pytest.approx(0.75)
    # normalizeVelocity: T_i = kv_i · Dtot/|kv_i| (Dtot = 1); a zero velocity stays zero
    assert I.spline_scalar_interpolator(k, v, 0.5, key_velocity=[5, 0],
                                        normalize_velocity=True) == pytest.approx(0.625)
    out = I.spline_position_interpolator(k, [(0, 0, 0), (1, 0, 0)], 0.5,
                                         key_velocity=[(0, 3, 0), (0, 0, 0)],
                                         normalize_velocity=True)
    assert_allclose(out, [0.5, 0.125, 0], **EXACT)


def test_spline_key_velocity_two_end_values():
    # keys [0, 0.5, 1], values [0, 1, 2], end velocities 3 and 0: T = [3, 1, 0]; F± = 1
    # f = 0.25 (s = 0.5): 0.5·0 + 0.5·1 + 0.125·3 - 0.125·1 = 0.75
    out = I.spline_scalar_interpolator([0, 0.5, 1], [0, 1, 2], 0.25, key_velocity=[3, 0])
    assert out == pytest.approx(0.75, abs=1e-12)


def test_spline_bad_key_velocity_count():
    with pytest.raises(GeometryError) as err:
        I.spline_scalar_interpolator([0, 0.5, 1], [0, 1, 2], 0.25, key_velocity=[1])
    assert err.value.field == "keyVelocity"


def test_spline_tangents_shapes():
    t0, t1 = I.spline_tangents([0, 0.25, 1], np.array([[0.0], [1.0], [3.0]]))
    assert t0.shape == t1.shape == (3, 1)
    assert_allclose(t0[:, 0], [0, 0.75, 0], **EXACT)
    assert_allclose(t1[:, 0], [0, 2.25, 0], **EXACT)


# ---------------------------------------------------------------- squad


def test_squad_two_keys_equals_slerp():
    kv = [(0, 1, 0, 0.2), (1, 1, 0, 2.0)]
    for f in (0.1, 0.5, 0.8):
        assert_same_rotation(I.squad_orientation_interpolator([0, 1], kv, f),
                             I.orientation_interpolator([0, 1], kv, f))


def test_squad_collinear_rotations_are_linear_in_angle():
    # about one axis every inner quaternion s_i equals q_i, so squad = slerp
    out = I.squad_orientation_interpolator([0, 0.5, 1], [(0, 1, 0, 0), (0, 1, 0, 1), (0, 1, 0, 2)],
                                           np.array([0.25, 0.5, 0.75]))
    assert_allclose(out, [[0, 1, 0, 0.5], [0, 1, 0, 1.0], [0, 1, 0, 1.5]], **EXACT)


def test_squad_passes_through_keys_and_is_continuous():
    k = [0, 0.3, 0.6, 1]
    kv = [(1, 0, 0, 0.5), (0, 1, 0, 1.0), (0, 0, 1, 2.0), (1, 1, 1, 0.4)]
    for ki, r in zip(k, kv):
        assert_same_rotation(I.squad_orientation_interpolator(k, kv, ki), r)
    for ki in k[1:-1]:
        a = I.squad_orientation_interpolator(k, kv, ki - 1e-9)
        b = I.squad_orientation_interpolator(k, kv, ki + 1e-9)
        assert_same_rotation(a, b, atol=1e-6)
    out = I.squad_orientation_interpolator(k, kv, np.linspace(0, 1, 101))
    assert np.all(np.isfinite(out))
    assert_allclose(np.linalg.norm(out[:, :3], axis=1), 1.0, rtol=0, atol=1e-12)


def test_squad_closed_changes_the_ends_only_when_first_equals_last():
    k = [0, 0.3, 0.6, 1]
    ring = [(0, 0, 1, 0), (0, 1, 0, 1.0), (1, 0, 0, 1.0), (0, 0, 1, 0)]
    open_ = I.squad_orientation_interpolator(k, ring, 0.15)
    closed = I.squad_orientation_interpolator(k, ring, 0.15, closed=True)
    assert not np.allclose(open_, closed)
    assert_unit_rotation(closed)
    not_ring = ring[:3] + [(0, 0, 1, 0.5)]
    assert_allclose(I.squad_orientation_interpolator(k, not_ring, 0.15, closed=True),
                    I.squad_orientation_interpolator(k, not_ring, 0.15), **EXACT)


# ---------------------------------------------------------------- EaseInEaseOut


def test_ease_in_ease_out_hand_values():
    # eo = eio[0].out = 0.5, ei = eio[1].in = 0.5, t = 1/(2 - 1) = 1
    k, e = [0, 1], [(0, 0.5), (0.5, 0)]
    assert_allclose(I.ease_in_ease_out(k, e, np.array([0.25, 0.5, 0.75])),
                    [0.125, 0.5, 0.875], **EXACT)
    # sum > 1 is normalised: (1, 1) -> (0.5, 0.5)
    assert_allclose(I.ease_in_ease_out(k, [(0, 1), (1, 0)], np.array([0.25, 0.5, 0.75])),
                    [0.125, 0.5, 0.875], **EXACT)
    assert isinstance(I.ease_in_ease_out(k, e, 0.3), float)


def test_ease_in_ease_out_identity_and_clamps():
    k = [0, 0.5, 1]
    zeros = [(0, 0)] * 3
    f = np.array([0.1, 0.25, 0.7])
    # all zeros: identity on the interval weight u (not mapped back to the keys)
    assert_allclose(I.ease_in_ease_out(k, zeros, f), [0.2, 0.5, 0.4], **EXACT)
    assert_allclose(I.ease_in_ease_out(k, zeros, f, map_to_keys=True), f, **EXACT)
    # negative sum: u unchanged
    assert_allclose(I.ease_in_ease_out(k, [(0, -1), (-1, 0), (0, 0)], 0.1), 0.2, **EXACT)
    # ease-in only (ei = 0) at u = 1: no 0/0
    assert I.ease_in_ease_out([0, 1], [(0, 0.4), (0, 0)], 1.0) == pytest.approx(1.0)
    assert I.ease_in_ease_out(k, zeros, -3.0) == 0.0
    assert I.ease_in_ease_out(k, zeros, 3.0) == 1.0


# ---------------------------------------------------------------- sequencers


def test_sequencers_step():
    k = [0, 0.5, 0.5, 1]
    assert I.integer_sequencer(k, [1, 2, 3, 4], 0.25) == 1
    assert I.integer_sequencer(k, [1, 2, 3, 4], 0.5) == 3          # later value wins
    assert I.integer_sequencer(k, [1, 2, 3, 4], 0.99) == 3
    assert I.integer_sequencer(k, [1, 2, 3, 4], 1.0) == 4
    assert I.integer_sequencer(k, [1, 2, 3, 4], -1.0) == 1
    assert I.integer_sequencer(k, [1, 2, 3, 4], 9.0) == 4
    out = I.boolean_sequencer([0, 0.5, 1], [True, False, True], np.array([0.0, 0.3, 0.5, 0.9, 1.0]))
    assert out.tolist() == [True, True, False, False, True]
    assert I.boolean_sequencer([0.5], [False], 0.0) is False
    assert isinstance(I.integer_sequencer([0], [7], 0.3), int)
