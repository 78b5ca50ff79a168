"""TimeSensor in closed form (x3dtrace.animation.timesensor) against X3D-NOTES.md section 5."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.testing import assert_allclose

from x3dtrace.animation import interpolate
from x3dtrace.animation.timesensor import TimeSensorState, check_timesensor, timesensor_state
from x3dtrace.model.errors import GeometryError


@pytest.mark.parametrize("ci", [0.0, -1.0, float("nan"), float("inf")])
def test_cycle_interval_must_be_positive(ci):
    with pytest.raises(GeometryError) as err:
        check_timesensor(ci)
    assert err.value.field == "cycleInterval"
    with pytest.raises(GeometryError):
        timesensor_state(0.5, cycle_interval=ci, loop=True)


def test_state_is_frozen():
    s = timesensor_state(0.0, loop=True)
    assert isinstance(s, TimeSensorState)
    with pytest.raises(Exception):
        s.fraction = 0.5


def test_looping_defaults_active_from_load_fraction_zero_at_start():
    s = timesensor_state(0.0, loop=True)
    assert s.is_active and s.emitted and not s.is_paused
    assert s.fraction == 0.0 and s.time == 0.0 and s.cycle_time == 0.0 and s.elapsed_time == 0.0
    s = timesensor_state(3.0, cycle_interval=2.0, loop=True, start_time=3.0)
    assert s.is_active and s.fraction == 0.0


@pytest.mark.parametrize("now, ci", [(2.0, 2.0), (4.0, 2.0), (6.0, 2.0), (1.5, 0.5), (3.0, 1.0)])
def test_exact_multiples_of_cycle_interval_give_one(now, ci):
    s = timesensor_state(now, cycle_interval=ci, loop=True)
    assert s.fraction == 1.0
    assert s.is_active
    assert s.cycle_time == pytest.approx(now)      # a new cycle begins at the boundary


def test_looping_fraction_and_cycle_time():
    s = timesensor_state(5.0, cycle_interval=2.0, loop=True, start_time=0.5)
    assert s.fraction == pytest.approx(0.25, abs=1e-12)
    assert s.cycle_time == pytest.approx(4.5) and s.elapsed_time == pytest.approx(4.5)
    assert s.time == 5.0


def test_seed_spline_at_four_seconds():
    # seed deck / notes "Reference values": cycleInterval 8, loop TRUE, t = 4 -> fraction
    # 0.5 -> SplinePositionInterpolator value (0, 0, 0)
    s = timesensor_state(4.0, cycle_interval=8.0, loop=True)
    assert s.fraction == 0.5
    out = interpolate.spline_position_interpolator(
        [0, 0.2, 0.4, 0.6, 0.8, 1],
        [(-5, -1, 0), (-3, 1, 0), (-1, -1, 0), (1, 1, 0), (3, -1, 0), (5, 1, 0)], s.fraction)
    assert_allclose(out, [0, 0, 0], rtol=0, atol=1e-9)


def test_non_looping_start_zero_runs_from_load():
    # project decision: t = 0 at load, so startTime 0 starts at load (a browser would not run it)
    s = timesensor_state(0.25, cycle_interval=1.0)
    assert s.is_active and s.fraction == 0.25 and s.cycle_time == 0.0


def test_non_looping_sensor_after_its_end():
    for now in (2.0, 2.5, 100.0):
        s = timesensor_state(now, cycle_interval=2.0, loop=False)
        assert not s.is_active and not s.is_paused
        assert s.emitted
        assert s.fraction == 1.0                    # the final tick sends exactly 1.0
        assert s.time == 2.0 and s.elapsed_time == 2.0 and s.cycle_time == 0.0
    s = timesensor_state(1.999, cycle_interval=2.0)
    assert s.is_active and s.fraction == pytest.approx(0.9995)


def test_future_start_has_emitted_nothing():
    s = timesensor_state(1.0, cycle_interval=2.0, loop=True, start_time=5.0)
    assert not s.is_active and not s.emitted
    assert s.time is None and s.cycle_time is None and s.fraction == 0.0


def test_disabled_is_never_active():
    for now in (0.0, 0.5, 10.0):
        s = timesensor_state(now, loop=True, enabled=False)
        assert not s.is_active and not s.emitted


def test_stop_time_not_after_start_is_ignored():
    for stop in (0.0, -3.0, 1.0):
        s = timesensor_state(10.25, loop=True, start_time=1.0, stop_time=stop)
        assert s.is_active and s.fraction == pytest.approx(0.25)


def test_stop_time_stops_a_looping_sensor():
    s = timesensor_state(2.5, cycle_interval=1.0, loop=True, stop_time=3.25)
    assert s.is_active and s.fraction == 0.5
    s = timesensor_state(7.0, cycle_interval=1.0, loop=True, stop_time=3.25)
    assert not s.is_active and s.emitted
    assert s.fraction == pytest.approx(0.25) and s.time == 3.25
    assert s.elapsed_time == 3.25 and s.cycle_time == 3.0
    # stopped exactly on a cycle boundary: last fraction 1.0, no new cycle at the stop
    s = timesensor_state(5.0, cycle_interval=1.0, loop=True, stop_time=3.0)
    assert not s.is_active and s.fraction == 1.0 and s.cycle_time == 2.0


def test_stop_time_before_the_end_of_a_non_looping_cycle():
    s = timesensor_state(9.0, cycle_interval=4.0, stop_time=1.0)
    assert not s.is_active and s.fraction == 0.25 and s.time == 1.0


def test_pause_and_resume():
    kw = dict(cycle_interval=4.0, loop=False, pause_time=1.0, resume_time=3.0)
    s = timesensor_state(0.5, **kw)
    assert s.is_active and not s.is_paused and s.fraction == 0.125
    # frozen during [1, 3)
    for now in (1.0, 2.0, 2.999):
        s = timesensor_state(now, **kw)
        assert s.is_active and s.is_paused
        assert s.fraction == 0.25 and s.elapsed_time == 1.0 and s.time == 1.0
    # resumes from the paused value; elapsedTime excludes the pause
    s = timesensor_state(3.0, **kw)
    assert s.is_active and not s.is_paused and s.fraction == 0.25
    s = timesensor_state(4.0, **kw)
    assert s.fraction == 0.5 and s.elapsed_time == 2.0 and s.time == 4.0
    # the cycle ends 2 s (the pause) later than startTime + cycleInterval
    s = timesensor_state(5.9, **kw)
    assert s.is_active and s.fraction == pytest.approx(0.975)
    s = timesensor_state(6.0, **kw)
    assert not s.is_active and s.fraction == 1.0 and s.elapsed_time == 4.0
    s = timesensor_state(50.0, **kw)
    assert not s.is_active and s.fraction == 1.0


def test_pause_without_resume_freezes_forever():
    # pauseTime > resumeTime (default 0): paused from pauseTime on
    for now in (1.5, 100.0):
        s = timesensor_state(now, cycle_interval=2.0, pause_time=1.5)
        assert s.is_active and s.is_paused and s.fraction == 0.75
    # resumeTime before pauseTime does not resume
    s = timesensor_state(9.0, cycle_interval=2.0, loop=True, pause_time=1.5, resume_time=1.0)
    assert s.is_paused and s.fraction == 0.75


def test_pause_outside_the_active_interval_is_ignored():
    s = timesensor_state(3.5, cycle_interval=1.0, loop=True, start_time=2.0, pause_time=1.0)
    assert not s.is_paused and s.fraction == 0.5
    s = timesensor_state(3.5, cycle_interval=1.0, start_time=0.0, pause_time=2.0)
    assert not s.is_active and s.fraction == 1.0 and s.time == 1.0
    s = timesensor_state(3.0, loop=True, pause_time=2.0, resume_time=2.0)   # equal: no pause
    assert not s.is_paused and s.fraction == 1.0


def test_pause_in_a_looping_sensor_shifts_cycle_times():
    kw = dict(cycle_interval=1.0, loop=True, pause_time=0.5, resume_time=2.5)
    s = timesensor_state(2.9, **kw)
    assert s.fraction == pytest.approx(0.9) and s.cycle_time == 0.0
    s = timesensor_state(3.0, **kw)
    assert s.fraction == 1.0 and s.cycle_time == 3.0 and s.elapsed_time == 1.0
    s = timesensor_state(3.75, **kw)
    assert s.fraction == 0.75 and s.cycle_time == 3.0


def test_stop_during_a_pause():
    s = timesensor_state(5.0, cycle_interval=4.0, loop=True, pause_time=1.0, stop_time=2.0)
    assert not s.is_active and not s.is_paused
    assert s.fraction == 0.25 and s.elapsed_time == 1.0 and s.time == 2.0


@settings(max_examples=300, deadline=None)
@given(st.floats(-100, 100), st.floats(1e-3, 50), st.floats(0, 1000))
def test_looping_fraction_in_unit_interval_and_zero_only_at_start(start, ci, dt):
    now = start + dt
    s = timesensor_state(now, cycle_interval=ci, loop=True, start_time=start)
    assert 0.0 <= s.fraction <= 1.0
    assert (s.fraction == 0.0) == (now - start == 0.0)
    assert math.isfinite(s.cycle_time) and s.cycle_time <= now + 1e-9


def test_fractions_over_frames_are_monotone_within_a_cycle():
    times = np.arange(0, 2.0, 1 / 30)
    fr = [timesensor_state(t, cycle_interval=2.0).fraction for t in times]
    assert all(b > a for a, b in zip(fr, fr[1:]))
    assert fr[0] == 0.0
