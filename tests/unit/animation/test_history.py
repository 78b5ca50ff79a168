"""The event history's TimeSensor rules (ISO/IEC 19775-1 8.4.1; X3D-NOTES section 5),
one event at a time on x3dtrace.animation.history's sensor, references from the rules."""

import warnings

import pytest

import x3dtrace
from tests.conftest import x3d
from x3dtrace import X3DWarning
from x3dtrace.animation import history as hs
from x3dtrace.animation.values import evaluate
from x3dtrace.model.errors import FileLoc
from x3dtrace.model.nodes import REGISTRY, Node


def sensor(**fields):
    node = Node(REGISTRY["TimeSensor"], fields, "ts", FileLoc())
    return hs._Sensor(node)


def fraction(s, t):
    state = s.state(t)
    return None if state is None else (state.fraction, state.is_active)


def test_start_time_is_ignored_while_active_and_followed_after():
    s = sensor(cycleInterval=2.0)                  # runs 0..2 from the file
    s.apply(1.0, "startTime", 1.0)                 # active: ignored
    assert fraction(s, 1.5) == (0.75, True)
    s.apply(3.0, "startTime", 3.0)                 # inactive: starts at 3
    assert fraction(s, 2.5) == (1.0, False)        # the first run's end until then
    assert fraction(s, 4.0) == (0.5, True)


def test_start_time_in_the_past_starts_now_counted_from_it():
    s = sensor(cycleInterval=4.0, startTime=1000.0)
    s.apply(2.0, "startTime", 1.0)                 # (2 − 1)/4 = 0.25 at 2
    assert fraction(s, 1.9) is None
    assert fraction(s, 2.0) == (0.25, True)
    s2 = sensor(cycleInterval=1.0, startTime=1000.0)
    s2.apply(5.0, "startTime", 1.0)                # its one cycle ended at 2: ignored
    assert fraction(s2, 6.0) is None


def test_stop_time_rules():
    s = sensor(cycleInterval=4.0, startTime=1.0)
    s.apply(2.0, "stopTime", 0.5)                  # ≤ startTime while active: ignored
    assert fraction(s, 3.0) == (0.5, True)
    s.apply(3.0, "stopTime", 3.5)                  # stops at 3.5
    assert fraction(s, 3.4)[1] is True
    assert fraction(s, 4.0) == (0.625, False)
    s3 = sensor(cycleInterval=4.0)
    s3.apply(2.0, "stopTime", 1.0)                 # in the past, > startTime: stops now
    assert fraction(s3, 3.0) == (0.5, False)


def test_cycle_interval_ignored_while_active():
    s = sensor(cycleInterval=2.0, loop=True)
    s.apply(1.0, "cycleInterval", 10.0)
    assert fraction(s, 3.0) == (0.5, True)


def test_loop_false_ends_with_the_current_cycle():
    s = sensor(cycleInterval=2.0, loop=True)
    s.apply(5.0, "loop", False)                    # cycle 2 runs 4..6
    assert fraction(s, 5.5) == (0.75, True)
    assert fraction(s, 7.0) == (1.0, False)


def test_enabled_false_stops_and_true_restarts_within_the_cycle():
    s = sensor(cycleInterval=4.0, loop=True)
    s.apply(1.0, "enabled", False)
    assert fraction(s, 2.0) == (0.25, False)       # frozen at the stop, inactive
    s.apply(3.0, "enabled", True)                  # loop: (3 − 0)/4 = 0.75, running again
    assert fraction(s, 3.0) == (0.75, True)


def test_pause_and_resume_events():
    s = sensor(cycleInterval=4.0)
    s.apply(1.0, "pauseTime", 1.0)
    s.apply(2.0, "resumeTime", 2.0)
    assert fraction(s, 1.5) == (0.25, True)
    assert s.state(1.5).is_paused
    assert fraction(s, 3.0) == (0.5, True)         # 2 s run, 1 s paused
    assert fraction(s, 5.5) == (1.0, False)        # ends at 5 instead of 4


def test_upcoming_discrete_events():
    s = sensor(cycleInterval=1.5, loop=True, startTime=0.5, stopTime=4.0)
    seen = []
    while (up := s.upcoming()) is not None:
        seen.append((up[0], s.sent(*up)))
    assert [t for t, _ in seen] == [0.5, 2.0, 3.5, 4.0]
    assert seen[0][1] == [("isActive", True), ("cycleTime", 0.5)]
    assert seen[1][1] == [("cycleTime", 2.0)]
    assert seen[-1][1] == [("isActive", False)]


def test_too_many_event_times_warn_and_stop(monkeypatch):
    monkeypatch.setattr(hs, "MAX_EVENT_TIMES", 5)
    scene = x3dtrace.loads(x3d("""
<TimeSensor DEF="a" cycleInterval="0.1" loop="true"/><TimeSensor DEF="b" startTime="1000"/>
<ROUTE fromNode="a" fromField="cycleTime" toNode="b" toField="set_startTime"/>"""))
    with pytest.warns(X3DWarning, match="the event history stops at t = 0.5 s"):
        evaluate(scene.graph, 3.0)


def test_history_is_the_same_whatever_its_horizon():
    text = x3d("""
<TimeSensor DEF="a" cycleInterval="0.7" loop="true"/><TimeSensor DEF="b" cycleInterval="0.3"
 startTime="1000"/><Transform DEF="t"/>
<ScalarInterpolator DEF="s" key="0 1" keyValue="0 1"/>
<ROUTE fromNode="a" fromField="cycleTime" toNode="b" toField="set_startTime"/>""")
    graph = x3dtrace.loads(text).graph
    short, long = hs.build(graph, 3.0), hs.build(graph, 50.0)
    b = graph.node("b")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        for t in (0.1, 0.75, 1.5, 2.9, 3.0):
            assert short.timesensor(b, t) == long.timesensor(b, t)
