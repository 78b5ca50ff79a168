"""Sensors that need no user, and events into TimeSensors followed (issue 16, items 1-2).

References come from the standard's rules written out in each test (X3D 19775-1
8.4.1, 22.4; X3D-NOTES section 5): a non-looping TimeSensor started at s with
cycleInterval c has fraction (t − s)/c at s ≤ t < s + c; a linear PositionInterpolator
with keys 0 1 gives v0 + f·(v1 − v0).
"""

import warnings

import numpy as np
import pytest
from numpy.testing import assert_allclose

import x3dtrace
from tests.conftest import x3d
from x3dtrace.animation.values import evaluate

BALL = """
<Transform DEF="ball"><Shape><Appearance><Material diffuseColor="1 0.5 0.2"/></Appearance>
<Sphere radius="0.7"/></Shape></Transform>
<PositionInterpolator DEF="move" key="0 1" keyValue="-2 0 0 2 0 0"/>
<ROUTE fromNode="clock" fromField="fraction_changed" toNode="move" toField="set_fraction"/>
<ROUTE fromNode="move" fromField="value_changed" toNode="ball" toField="set_translation"/>
"""


def _x(scene, t, node="ball"):
    return evaluate(scene.graph, t).get(scene.graph.node(node), "translation")


def _interp(fraction):
    """PositionInterpolator key 0 1, keyValue (−2,0,0) (2,0,0) at ``fraction``."""
    return np.array([-2.0 + 4.0 * fraction, 0.0, 0.0])


def _loads(body, **kw):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        scene = x3dtrace.loads(x3d(body, **kw))
    return scene, [str(w.message) for w in caught]


# A clock a browser would not start by itself: its startTime lies in the future.
CLOCK = '<TimeSensor DEF="clock" cycleInterval="4" startTime="1000"/>'


def test_proximity_sensor_around_the_camera_starts_a_clock_at_load():
    scene, messages = _loads(f"""
<Viewpoint position="0 0 10"/>
<ProximitySensor DEF="near" center="0 0 9" size="4 4 4"/>{CLOCK}{BALL}
<ROUTE fromNode="near" fromField="enterTime" toNode="clock" toField="set_startTime"/>""")
    assert not [m for m in messages if "not followed" in m]
    # enterTime = 0 at load (the camera starts inside) → startTime 0; at t = 1.5 the
    # fraction is 1.5 / 4 = 0.375 → x = −2 + 4·0.375 = −0.5.
    assert_allclose(_x(scene, 1.5), _interp(1.5 / 4))
    assert_allclose(_x(scene, 1.5), [-0.5, 0, 0])
    # After the one cycle: fraction 1 → (2, 0, 0).
    assert_allclose(_x(scene, 4.5), [2, 0, 0])
    probe = evaluate(scene.graph, 1.5)
    assert probe.get(scene.graph.node("clock"), "startTime") == 0.0


def test_proximity_sensor_away_from_the_camera_starts_nothing():
    scene, _ = _loads(f"""
<Viewpoint position="0 0 10"/>
<ProximitySensor DEF="near" center="0 0 -20" size="4 4 4"/>{CLOCK}{BALL}
<ROUTE fromNode="near" fromField="enterTime" toNode="clock" toField="set_startTime"/>""")
    assert_allclose(_x(scene, 1.5), [0, 0, 0])              # the file's translation


def test_proximity_sensor_reports_the_camera_in_its_coordinates():
    # The sensor sits in a Transform translated by (1, 2, 3) and turned 90° about y; the
    # camera at (0, 0, 10) is, in the sensor's frame, R(y, −90°)·((0,0,10) − (1,2,3)).
    scene, _ = _loads("""
<Viewpoint position="0 0 10"/>
<Transform translation="1 2 3" rotation="0 1 0 1.5707963267948966">
  <ProximitySensor DEF="near" size="100 100 100"/></Transform>
<Transform DEF="hud"/>
<ROUTE fromNode="near" fromField="position_changed" toNode="hud" toField="set_translation"/>
<ROUTE fromNode="near" fromField="orientation_changed" toNode="hud" toField="set_rotation"/>""")
    values = evaluate(scene.graph, 0.7)
    d = np.array([0, 0, 10.0]) - [1, 2, 3]
    # R(y, −θ) applied to d: x' = x cosθ − z sinθ, z' = x sinθ + z cosθ with θ = 90°.
    expected = [d[0] * 0 - d[2] * 1, d[1], d[0] * 1 + d[2] * 0]
    assert_allclose(values.get(scene.graph.node("hud"), "translation"), expected, atol=1e-9)
    rotation = values.get(scene.graph.node("hud"), "rotation")
    # The camera is unrotated in the world; in the sensor's frame it is turned −90° about y.
    assert_allclose(np.array(rotation[:3]) * rotation[3], [0, -np.pi / 2, 0], atol=1e-9)


def test_visibility_sensor_out_of_view_starts_nothing_and_in_view_starts():
    behind = f"""
<Viewpoint position="0 0 10"/>
<VisibilitySensor DEF="seen" center="0 0 30" size="1 1 1"/>{CLOCK}{BALL}
<ROUTE fromNode="seen" fromField="enterTime" toNode="clock" toField="set_startTime"/>"""
    scene, _ = _loads(behind)
    assert_allclose(_x(scene, 1.5), [0, 0, 0])
    aside = behind.replace('center="0 0 30"', 'center="40 0 0"')       # far off to the side
    scene, _ = _loads(aside)
    assert_allclose(_x(scene, 1.5), [0, 0, 0])
    front = behind.replace('center="0 0 30"', 'center="0 0 0"')
    scene, _ = _loads(front)
    assert_allclose(_x(scene, 1.5), _interp(1.5 / 4))


def test_load_sensor_fires_at_load():
    scene, _ = _loads(f"""
<LoadSensor DEF="ld"><ImageTexture containerField="watchList" url='"none.png"'/></LoadSensor>
{CLOCK}{BALL}
<ROUTE fromNode="ld" fromField="loadTime" toNode="clock" toField="startTime"/>""")
    assert_allclose(_x(scene, 1.0), _interp(1.0 / 4))


CHAIN = """
<TimeSensor DEF="a" cycleInterval="1"/>
<BooleanFilter DEF="ended"/><TimeTrigger DEF="when"/>
<TimeSensor DEF="clock" cycleInterval="2" startTime="1000"/>
<ROUTE fromNode="a" fromField="isActive" toNode="ended" toField="set_boolean"/>
<ROUTE fromNode="ended" fromField="inputFalse" toNode="when" toField="set_boolean"/>
<ROUTE fromNode="when" fromField="triggerTime" toNode="clock" toField="set_startTime"/>
""" + BALL


def test_chain_starts_the_second_sensor_when_the_first_cycle_ends():
    scene, messages = _loads(CHAIN)
    assert not [m for m in messages if "not followed" in m]
    # a runs 0..1 (startTime 0, cycleInterval 1, no loop): isActive FALSE at 1 →
    # inputFalse → triggerTime 1 → clock.startTime 1; clock's fraction at t is (t − 1)/2.
    assert_allclose(_x(scene, 0.5), [0, 0, 0])                  # clock not started yet
    for t in (1.0, 1.5, 2.5, 2.9):
        assert_allclose(_x(scene, t), _interp((t - 1) / 2), err_msg=f"t={t}")
    assert_allclose(_x(scene, 3.5), [2, 0, 0])                  # its one cycle is over


def test_cycle_time_restarts_only_an_inactive_sensor():
    # a loops with cycleInterval 1: cycleTime at 0, 1, 2, … into clock.startTime; clock
    # (cycleInterval 1.5) ignores startTime while active: starts 0, ends 1.5, ignores the
    # event at 1, restarts at 2.
    scene, _ = _loads("""
<TimeSensor DEF="a" cycleInterval="1" loop="true"/>
<TimeSensor DEF="clock" cycleInterval="1.5" startTime="1000"/>
<ROUTE fromNode="a" fromField="cycleTime" toNode="clock" toField="set_startTime"/>""" + BALL)
    assert_allclose(_x(scene, 0.75), _interp(0.75 / 1.5))
    assert_allclose(_x(scene, 1.2), _interp(1.2 / 1.5))         # not restarted at 1
    assert_allclose(_x(scene, 1.75), [2, 0, 0])                 # ended at 1.5: fraction 1
    assert_allclose(_x(scene, 2.75), _interp(0.75 / 1.5))       # restarted at 2


def test_stop_and_enabled_events_follow_the_rules():
    # stop: b's isActive TRUE at 0.5 → TimeTrigger → clock.stopTime 0.5 ≤ startTime? No:
    # clock started at 0 (startTime 0), so stopTime 0.5 > 0 stops it at 0.5.
    scene, _ = _loads("""
<TimeSensor DEF="b" cycleInterval="1" startTime="0.5"/>
<TimeTrigger DEF="go"/>
<TimeSensor DEF="clock" cycleInterval="4"/>
<ROUTE fromNode="b" fromField="isActive" toNode="go" toField="set_boolean"/>
<ROUTE fromNode="go" fromField="triggerTime" toNode="clock" toField="set_stopTime"/>""" + BALL)
    assert_allclose(_x(scene, 0.25), _interp(0.25 / 4))
    assert_allclose(_x(scene, 3.0), _interp(0.5 / 4))           # frozen at the stop
    # enabled FALSE from a's end at 1 stops the clock there.
    scene, _ = _loads("""
<TimeSensor DEF="a" cycleInterval="1"/>
<TimeSensor DEF="clock" cycleInterval="4"/>
<ROUTE fromNode="a" fromField="isActive" toNode="clock" toField="set_enabled"/>""" + BALL)
    assert_allclose(_x(scene, 0.5), _interp(0.5 / 4))
    assert_allclose(_x(scene, 2.0), _interp(1.0 / 4))


def test_frames_in_any_order_equal_the_serial_ones():
    body = f"""<Viewpoint position="0 0 10"/>
<ProximitySensor DEF="near" center="0 0 9" size="4 4 4"/>{CHAIN}
<ROUTE fromNode="near" fromField="enterTime" toNode="a" toField="set_startTime"/>"""
    times = [0.0, 0.5, 1.0, 1.5, 2.25, 3.0, 4.0]
    serial = x3dtrace.loads(x3d(body))
    forward = [serial.render(24, 18, time=t).tobytes() for t in times]
    assert len(set(forward)) > 3                                 # the ball moves
    fresh = x3dtrace.loads(x3d(body))
    backward = [fresh.render(24, 18, time=t).tobytes() for t in reversed(times)]
    assert backward[::-1] == forward
    again = [serial.render(24, 18, time=t).tobytes() for t in reversed(times)]
    assert again[::-1] == forward


def test_camera_moving_into_a_proximity_sensor_enters_when_it_crosses():
    # The viewpoint moves from z = 10 to z = 0 over 4 s (z = 10 − 2.5 t); the sensor's
    # box spans z ≤ 5 (center 0 0 0, size 10): the camera enters at t = 2.
    scene, _ = _loads("""
<Viewpoint DEF="cam" position="0 0 10"/>
<TimeSensor DEF="fly" cycleInterval="4"/>
<PositionInterpolator DEF="path" key="0 1" keyValue="0 0 10 0 0 0"/>
<ROUTE fromNode="fly" fromField="fraction_changed" toNode="path" toField="set_fraction"/>
<ROUTE fromNode="path" fromField="value_changed" toNode="cam" toField="set_position"/>
<ProximitySensor DEF="near" size="10 10 10"/>
<TimeSensor DEF="clock" cycleInterval="4" startTime="1000"/>
<ROUTE fromNode="near" fromField="enterTime" toNode="clock" toField="set_startTime"/>""" +
        BALL.replace('fromNode="clock"', 'fromNode="clock"'))
    assert_allclose(_x(scene, 1.9), [0, 0, 0])
    start = evaluate(scene.graph, 3.0).get(scene.graph.node("clock"), "startTime")
    assert abs(start - 2.0) < 1e-5
    assert_allclose(_x(scene, 3.0), _interp(1.0 / 4), atol=1e-5)


@pytest.mark.parametrize("field", ["startTime", "set_enabled"])
def test_followed_routes_no_longer_warn(field):
    _, messages = _loads(f"""<TimeSensor DEF="a"/><TimeSensor DEF="b"/>
<ROUTE fromNode="a" fromField="isActive" toNode="b" toField="{field
    if field != 'startTime' else 'set_startTime'}"/>""".replace(
        'fromField="isActive" toNode="b" toField="set_startTime"',
        'fromField="cycleTime" toNode="b" toField="set_startTime"'))
    assert not [m for m in messages if "not followed" in m]


def _render_in_process(args):
    text, t = args
    return x3dtrace.loads(text).render(24, 18, time=t).tobytes()


def test_frames_in_other_processes_equal_the_serial_ones():
    import concurrent.futures
    import multiprocessing

    text = x3d(f"""<Viewpoint position="0 0 10"/>
<ProximitySensor DEF="near" center="0 0 9" size="4 4 4"/>{CHAIN}
<ROUTE fromNode="near" fromField="enterTime" toNode="a" toField="set_startTime"/>""")
    times = [2.5, 0.5, 1.5, 3.0]
    scene = x3dtrace.loads(text)
    serial = [scene.render(24, 18, time=t).tobytes() for t in sorted(times)]
    with concurrent.futures.ProcessPoolExecutor(
            2, mp_context=multiprocessing.get_context("spawn")) as pool:
        parallel = dict(zip(times, pool.map(_render_in_process, [(text, t) for t in times])))
    assert [parallel[t] for t in sorted(times)] == serial


def test_script_initialize_and_event_functions_start_a_clock():
    # initialize() sends go = 0.5 at load → startTime 0.5: fraction (1 − 0.5)/4 at t = 1.
    scene, _ = _loads(f"""{CLOCK}{BALL}
<Script DEF="s"><field name="go" type="SFTime" accessType="outputOnly"/><![CDATA[ecmascript:
function initialize() {{ go = 0.5; }}
]]></Script>
<ROUTE fromNode="s" fromField="go" toNode="clock" toField="set_startTime"/>""")
    assert_allclose(_x(scene, 0.4), [0, 0, 0])
    assert_allclose(_x(scene, 1.0), _interp(0.5 / 4))
    # A script as a function of its input at that timestamp: a's end (isActive FALSE at
    # 1) → the script sends startTime = timestamp + 0.25 → the clock starts at 1.25.
    scene, _ = _loads(f"""<TimeSensor DEF="a" cycleInterval="1"/>{CLOCK}{BALL}
<Script DEF="s"><field name="active" type="SFBool" accessType="inputOnly"/>
<field name="go" type="SFTime" accessType="outputOnly"/><![CDATA[ecmascript:
function active(value, now) {{ if (!value) go = now + 0.25; }}
]]></Script>
<ROUTE fromNode="a" fromField="isActive" toNode="s" toField="active"/>
<ROUTE fromNode="s" fromField="go" toNode="clock" toField="set_startTime"/>""")
    assert_allclose(_x(scene, 1.2), [0, 0, 0])
    assert_allclose(_x(scene, 2.25), _interp(1.0 / 4))
