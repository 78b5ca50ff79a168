"""The ROUTE event cascade (x3dtrace.animation.events) through whole scenes (X3D-NOTES section 5).

Each test loads a small scene, asks ``x3dtrace.animation.values.evaluate`` for field
values at a time, and, where a field is rendered, checks the image follows.
The images are tiny (at most 41×31, 1 sample per pixel).
"""

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

import x3dtrace
from tests.conftest import x3d
from x3dtrace import X3DError, X3DWarning
from x3dtrace.animation import interpolate as ip
from x3dtrace.animation.values import evaluate

W, H = 41, 31
CENTRE = (H // 2, W // 2)


def load(text, tmp_path, name="scene.x3d"):
    path = tmp_path / name
    path.write_text(text)
    return x3dtrace.load(path)


def value(scene, t, node, field, **kw):
    return evaluate(scene.graph, t, **kw).get(scene.graph.node(node), field)


# -- sensors through scenes (acceptance 4) ---------------------------------------------------
def sensor_scene(**fields):
    """A TimeSensor whose fraction_changed goes straight into Material.shininess (SFFloat)
    and whose isActive goes into DirectionalLight.on (SFBool): two observable sinks."""
    attrs = " ".join(f'{k}="{v}"' for k, v in fields.items())
    return x3dtrace.loads(x3d(f"""
        <TimeSensor DEF="ts" {attrs}/>
        <DirectionalLight DEF="sun" on="false"/>
        <Shape><Appearance><Material DEF="m" shininess="0.77"/></Appearance><Box/></Shape>
        <ROUTE fromNode="ts" fromField="fraction_changed" toNode="m" toField="shininess"/>
        <ROUTE fromNode="ts" fromField="isActive" toNode="sun" toField="on"/>"""))


@pytest.mark.parametrize("t, fraction", [(0.0, 0.0), (1.0, 0.5), (2.0, 1.0), (4.0, 1.0),
                                         (6.0, 1.0), (2.5, 0.25), (8.0, 1.0)])
def test_looping_sensor_at_exact_multiples_of_the_cycle_sends_one(t, fraction):
    scene = sensor_scene(cycleInterval=2, loop="true")
    assert value(scene, t, "m", "shininess") == fraction
    assert value(scene, t, "sun", "on") is True


@pytest.mark.parametrize("t, fraction, active", [(1.0, 0.5, True), (2.0, 1.0, False),
                                                 (3.0, 1.0, False), (100.0, 1.0, False)])
def test_non_looping_sensor_after_its_end_stays_at_one_and_inactive(t, fraction, active):
    scene = sensor_scene(cycleInterval=2)
    assert value(scene, t, "m", "shininess") == fraction
    assert value(scene, t, "sun", "on") is active


def test_sensor_before_its_start_sends_nothing():
    scene = sensor_scene(cycleInterval=2, loop="true", startTime=5)
    assert value(scene, 4.9, "m", "shininess") == pytest.approx(0.77)     # the file's value
    assert value(scene, 4.9, "sun", "on") is False
    assert value(scene, 5.5, "m", "shininess") == 0.25


def test_pause_freezes_the_fraction_and_resume_continues_from_it():
    scene = sensor_scene(cycleInterval=4, loop="true", pauseTime=1, resumeTime=3)
    assert value(scene, 0.5, "m", "shininess") == 0.125
    for t in (1.0, 2.0, 2.999):                        # paused during [1, 3)
        assert value(scene, t, "m", "shininess") == 0.25
    assert value(scene, 3.0, "m", "shininess") == 0.25
    assert value(scene, 4.0, "m", "shininess") == 0.5  # 4 − 2 s of pause = 2 s of running
    assert value(scene, 6.0, "m", "shininess") == 1.0


@pytest.mark.parametrize("stop", [0.5, 1.0])
def test_stop_time_at_or_before_start_time_is_ignored(stop):
    scene = sensor_scene(cycleInterval=2, loop="true", startTime=1, stopTime=stop)
    assert value(scene, 10.5, "m", "shininess") == 0.75
    assert value(scene, 10.5, "sun", "on") is True


def test_stop_time_after_start_stops_the_sensor():
    scene = sensor_scene(cycleInterval=2, loop="true", startTime=1, stopTime=4)
    assert value(scene, 3.5, "sun", "on") is True
    assert value(scene, 4.5, "sun", "on") is False
    assert value(scene, 4.5, "m", "shininess") == 0.5   # the final tick at stopTime = 4


@pytest.mark.parametrize("ci", ["0", "-2", "0.0"])
def test_cycle_interval_not_positive_is_rejected_at_load_with_file_and_line(tmp_path, ci):
    text = x3d(f'\n\n<TimeSensor DEF="clock" cycleInterval="{ci}" loop="true"/>')
    with pytest.raises(X3DError, match=r"scene\.x3d:3: TimeSensor 'clock'\.cycleInterval: "
                                       r"must be a finite time > 0"):
        load(text, tmp_path)


# -- orientation in a scene (acceptance 3) ---------------------------------------------------
@pytest.mark.parametrize("key_value", [
    "0 1 0 0, 0 1 0 3.14159265358979",            # exactly opposite-ish: half a turn
    "1 0 0 0, 0 0 1 0",                           # two identity rotations, different axes
    "0 1 0 0, 0 1 0 5.0",                         # the shortest arc goes through 2π
    "0 0 0 1, 0 1 0 1",                           # a zero axis is the identity
])
def test_orientation_interpolator_into_a_rotation_renders_finite(key_value):
    scene = x3dtrace.loads(x3d(f"""
        <Viewpoint position="0 0 6"/>
        <TimeSensor DEF="ts" cycleInterval="4" loop="true"/>
        <OrientationInterpolator DEF="oi" key="0 1" keyValue="{key_value}"/>
        <Transform DEF="box"><Shape><Appearance><Material/></Appearance>
            <Box size="2 1 0.5"/></Shape></Transform>
        <ROUTE fromNode="ts" fromField="fraction_changed" toNode="oi" toField="set_fraction"/>
        <ROUTE fromNode="oi" fromField="value_changed" toNode="box" toField="rotation"/>"""))
    keys = np.array([[float(x) for x in kv.split()] for kv in key_value.split(",")])
    for t in (0.0, 1.0, 2.0, 3.0):
        rotation = value(scene, t, "box", "rotation")
        assert np.all(np.isfinite(rotation))
        assert_allclose(rotation, ip.orientation_interpolator([0, 1], keys, t / 4), atol=1e-12)
        image = scene.render(W, H, time=t)
        assert np.all(np.isfinite(image)) and image.max() > 0


def test_orientation_rotates_the_rendered_box():
    scene = x3dtrace.loads(x3d("""
        <Viewpoint position="0 0 6"/>
        <TimeSensor DEF="ts" cycleInterval="4" loop="true"/>
        <OrientationInterpolator DEF="oi" key="0 1" keyValue="0 0 1 0, 0 0 1 3.14159265358979"/>
        <Transform DEF="box"><Shape><Appearance><Material/></Appearance>
            <Box size="3 0.4 0.4"/></Shape></Transform>
        <ROUTE fromNode="ts" fromField="fraction_changed" toNode="oi" toField="set_fraction"/>
        <ROUTE fromNode="oi" fromField="value_changed" toNode="box" toField="rotation"/>"""))
    def extent(t):                                            # covered columns, rows
        covered = scene.render_result(W, W, time=t).tri >= 0
        return covered.any(axis=0).sum(), covered.any(axis=1).sum()

    wide, diagonal, upright = extent(0.0), extent(1.0), extent(2.0)   # 0°, 45°, 90°
    assert wide[0] > 3 * wide[1]
    assert upright[1] > 3 * upright[0]
    assert abs(diagonal[0] - diagonal[1]) <= 1


# -- the cascade ---------------------------------------------------------------------------
CASCADE = x3d("""
    <Viewpoint DEF="vp" position="0 0 10"/>
    <TimeSensor DEF="ts" cycleInterval="4" loop="true"/>
    <PositionInterpolator DEF="pi" key="0 1" keyValue="0 0 10  0 0 20"/>
    <Transform DEF="A"/><Transform DEF="B"/><Transform DEF="C"/>
    <ROUTE fromNode="ts" fromField="fraction_changed" toNode="pi" toField="set_fraction"/>
    <ROUTE fromNode="pi" fromField="value_changed" toNode="A" toField="set_translation"/>
    <ROUTE fromNode="pi" fromField="value_changed" toNode="C" toField="translation"/>
    <ROUTE fromNode="A" fromField="translation_changed" toNode="B" toField="translation"/>
    <ROUTE fromNode="B" fromField="translation" toNode="A" toField="set_translation"/>""")


def test_fan_out_reaches_every_target():
    scene = x3dtrace.loads(CASCADE)
    for name in "ABC":
        assert_allclose(value(scene, 1.0, name, "translation"), (0, 0, 12.5), atol=1e-12)


def test_a_loop_is_broken_at_one_event_per_field_per_timestamp():
    scene = x3dtrace.loads(CASCADE)
    values = evaluate(scene.graph, 2.0)
    changed = dict(values.changed_items())
    a, b = scene.graph.node("A"), scene.graph.node("B")
    assert_allclose(changed[(a.serial, "translation")], (0, 0, 15))
    assert_allclose(changed[(b.serial, "translation")], (0, 0, 15))
    # nothing else changed: Transform A got its value once and the loop stopped at B → A
    assert not values.is_changed(a, "rotation") and not values.is_changed(b, "rotation")


def test_a_loop_with_no_source_event_does_nothing():
    scene = x3dtrace.loads(x3d("""
        <Transform DEF="A" translation="1 2 3"/><Transform DEF="B"/>
        <ROUTE fromNode="A" fromField="translation_changed" toNode="B" toField="set_translation"/>
        <ROUTE fromNode="B" fromField="translation_changed" toNode="A" toField="set_translation"/>
        <TimeSensor loop="true"/>"""))
    values = evaluate(scene.graph, 1.0)
    assert list(values.changed_items()) == []
    assert_allclose(values.get(scene.graph.node("B"), "translation"), (0, 0, 0))


@pytest.mark.parametrize("from_field, to_field", [
    ("value_changed", "translation"), ("value_changed", "set_translation")])
def test_set_and_changed_aliases_address_the_same_field(from_field, to_field):
    scene = x3dtrace.loads(x3d(f"""
        <TimeSensor DEF="ts" cycleInterval="2" loop="true"/>
        <PositionInterpolator DEF="pi" key="0 1" keyValue="0 0 0  4 0 0"/>
        <Transform DEF="T"/><Transform DEF="U"/>
        <ROUTE fromNode="ts" fromField="fraction_changed" toNode="pi" toField="set_fraction"/>
        <ROUTE fromNode="pi" fromField="{from_field}" toNode="T" toField="{to_field}"/>
        <ROUTE fromNode="T" fromField="translation_changed" toNode="U" toField="set_translation"/>
        """))
    assert [r.to_field for r in scene.graph.routes][1:] == ["translation", "translation"]
    assert [r.from_field for r in scene.graph.routes][2] == "translation"
    assert_allclose(value(scene, 0.5, "T", "translation"), (1, 0, 0))
    assert_allclose(value(scene, 0.5, "U", "translation"), (1, 0, 0))


def test_events_never_write_the_scene_graph():
    scene = x3dtrace.loads(CASCADE)
    before = scene.graph.node("A").values["translation"]
    evaluate(scene.graph, 3.0)
    assert scene.graph.node("A").values["translation"] is before
    assert_allclose(before, (0, 0, 0))


def test_routed_diffuse_colour_is_the_rendered_colour():
    # Headlight only: it looks down −Z onto the Box's front face, N·L = 1 and no specular,
    # so the centre pixel is exactly diffuseColor (X3D-NOTES 1.1).
    scene = x3dtrace.loads(x3d("""
        <Viewpoint position="0 0 6"/>
        <TimeSensor DEF="ts" cycleInterval="4" loop="true"/>
        <ColorInterpolator DEF="ci" key="0 1" keyValue="1 0 0  0 0 1"/>
        <Shape><Appearance><Material DEF="m" diffuseColor="1 1 1"/></Appearance><Box/></Shape>
        <ROUTE fromNode="ts" fromField="fraction_changed" toNode="ci" toField="set_fraction"/>
        <ROUTE fromNode="ci" fromField="value_changed" toNode="m" toField="set_diffuseColor"/>"""))
    for t in (0.0, 1.0, 2.0, 3.0):
        expected = ip.color_interpolator([0, 1], [[1, 0, 0], [0, 0, 1]], t / 4)
        assert_allclose(value(scene, t, "m", "diffuseColor"), expected, atol=1e-12)
        assert_allclose(scene.render(W, H, time=t)[CENTRE], expected, atol=1e-6)


def test_routed_viewpoint_position_moves_the_camera():
    scene = x3dtrace.loads(x3d("""
        <Viewpoint DEF="vp" position="0 0 5"/>
        <TimeSensor DEF="ts" cycleInterval="2" loop="true"/>
        <PositionInterpolator DEF="pi" key="0 1" keyValue="0 0 5  0 0 20"/>
        <Shape><Appearance><Material/></Appearance><Box/></Shape>
        <ROUTE fromNode="ts" fromField="fraction_changed" toNode="pi" toField="set_fraction"/>
        <ROUTE fromNode="pi" fromField="value_changed" toNode="vp" toField="set_position"/>"""))
    near = scene.render_result(W, H, time=0.0)
    far = scene.render_result(W, H, time=1.0)
    assert_allclose(near.frame.camera.position, (0, 0, 5))
    assert_allclose(far.frame.camera.position, (0, 0, 12.5))
    assert (far.tri >= 0).sum() < (near.tri >= 0).sum() / 4


def test_routed_which_choice_switches_the_rendered_child():
    scene = x3dtrace.loads(x3d("""
        <Viewpoint position="0 0 6"/>
        <TimeSensor DEF="ts" cycleInterval="3" loop="true"/>
        <IntegerSequencer DEF="seq" key="0 0.3333 0.6666" keyValue="0 1 -1"/>
        <Switch DEF="sw" whichChoice="0">
          <Shape><Appearance><Material diffuseColor="1 0 0"/></Appearance><Box/></Shape>
          <Shape><Appearance><Material diffuseColor="0 1 0"/></Appearance><Box/></Shape>
        </Switch>
        <ROUTE fromNode="ts" fromField="fraction_changed" toNode="seq" toField="set_fraction"/>
        <ROUTE fromNode="seq" fromField="value_changed" toNode="sw" toField="whichChoice"/>"""))
    assert [value(scene, t, "sw", "whichChoice") for t in (0.5, 1.5, 2.5)] == [0, 1, -1]
    assert_allclose(scene.render(W, H, time=0.5)[CENTRE], (1, 0, 0), atol=1e-6)
    assert_allclose(scene.render(W, H, time=1.5)[CENTRE], (0, 1, 0), atol=1e-6)
    assert scene.render(W, H, time=2.5).max() == 0                  # no child, no Background


def test_routed_coordinate_points_change_the_rendered_mesh(monkeypatch):
    scene = x3dtrace.loads(x3d("""
        <Viewpoint position="0 0 10"/>
        <TimeSensor DEF="ts" cycleInterval="2" loop="true"/>
        <CoordinateInterpolator DEF="coi" key="0 1"
            keyValue="-1 -1 0  1 -1 0  0 1 0   -3 -3 0  3 -3 0  0 3 0"/>
        <Shape><Appearance><Material/></Appearance>
          <IndexedFaceSet solid="false" coordIndex="0 1 2 -1">
            <Coordinate DEF="co" point="-1 -1 0  1 -1 0  0 1 0"/></IndexedFaceSet></Shape>
        <ROUTE fromNode="ts" fromField="fraction_changed" toNode="coi" toField="set_fraction"/>
        <ROUTE fromNode="coi" fromField="value_changed" toNode="co" toField="set_point"/>"""))
    points = value(scene, 1.0, "co", "point")
    assert points.shape == (3, 3) and not points.flags.writeable
    assert_allclose(points, [[-2, -2, 0], [2, -2, 0], [0, 2, 0]])
    areas = [(scene.render_result(W, H, time=t).tri >= 0).sum() for t in (0.0, 0.5, 1.0)]
    assert areas[0] < areas[1] < areas[2]
    assert areas[2] == pytest.approx(4 * areas[0], rel=0.15)        # twice the size


def test_spline_scalar_interpolator_through_a_route_uses_the_spec_or_seed_form():
    # X3D-NOTES 6.2, non-uniform keys [0, 0.25, 1], values [0, 1, 3]: SFFloat into
    # DirectionalLight.intensity (not clamped by an event).
    scene = x3dtrace.loads(x3d("""
        <TimeSensor DEF="ts" cycleInterval="8" loop="true"/>
        <SplineScalarInterpolator DEF="s" key="0 0.25 1" keyValue="0 1 3"/>
        <DirectionalLight DEF="sun"/>
        <ROUTE fromNode="ts" fromField="fraction_changed" toNode="s" toField="set_fraction"/>
        <ROUTE fromNode="s" fromField="value_changed" toNode="sun" toField="intensity"/>"""))
    for t, spec, seed in [(1.0, 0.21875, 0.3125), (4.0, 1.62963, 1.74074),
                          (6.0, 2.53704, 2.59259)]:
        assert value(scene, t, "sun", "intensity") == pytest.approx(spec, abs=5e-6)
        assert value(scene, t, "sun", "intensity", seed_splines=True) == \
            pytest.approx(seed, abs=5e-6)


# -- bad input (acceptance 7) ----------------------------------------------------------------
ROUTE_HEAD = ('\n<TimeSensor DEF="ts"/>\n<ScalarInterpolator DEF="si"/>\n'
              '<Transform DEF="tr"/>\n')


@pytest.mark.parametrize("route, message", [
    ('fromNode="ts" fromField="fraction_changed" toNode="nope" toField="set_fraction"',
     r"ROUTE\.toNode: no node DEF 'nope'"),
    ('fromNode="nada" fromField="fraction_changed" toNode="si" toField="set_fraction"',
     r"ROUTE\.fromNode: no node DEF 'nada'"),
    # A field the node lacks altogether is a warning (tests/features/test_going_on.py).
    ('fromNode="ts" fromField="fraction_changed" toNode="si" toField="value_changed"',
     r"ROUTE\.toField: .* no input field 'value_changed'"),
    ('fromNode="ts" fromField="fraction_changed" toNode="tr" toField="translation"',
     r"ROUTE: type mismatch: TimeSensor 'ts'\.fraction_changed is SFFloat, "
     r"Transform 'tr'\.translation is SFVec3f"),
    ('fromNode="ts" fromField="fraction_changed" toNode="si"',
     r"ROUTE: ROUTE lacks toField"),
])
def test_bad_route_is_an_error_with_file_and_line(tmp_path, route, message):
    text = x3d(ROUTE_HEAD + f"<ROUTE {route}/>")
    with pytest.raises(X3DError, match=r"scene\.x3d:5: " + message):
        load(text, tmp_path)


@pytest.mark.parametrize("node, key, key_value, message", [
    ("PositionInterpolator", "0 0.5 1", "0 0 0  1 1 1",
     r"PositionInterpolator 'p'\.keyValue: 2 values for 3 keys \(need 3\)"),
    ("ScalarInterpolator", "0 1 0.5", "0 1 2",
     r"ScalarInterpolator 'p'\.key: keys must be non-decreasing, but key\[2\] = 0\.5 follows"),
    ("SplinePositionInterpolator", "0 1", "0 0 0",
     r"SplinePositionInterpolator 'p'\.keyValue: 1 values for 2 keys"),
    ("ScalarInterpolator", "0 nan", "0 1", r"ScalarInterpolator 'p'\.key"),
])
def test_bad_keys_are_errors_with_file_and_line(tmp_path, node, key, key_value, message):
    text = x3d(f'\n\n<{node} DEF="p" key="{key}" keyValue="{key_value}"/>')
    with pytest.raises(X3DError, match=r"scene\.x3d:3: " + message):
        load(text, tmp_path)


@pytest.mark.parametrize("node, key, key_value, message", [
    ("ScalarInterpolator", "0 1", "0 1 2", r"keyValue has 3 values for 2 keys"),
    ("CoordinateInterpolator", "0 1", "0 0 0  1 1 1  2 2 2",
     r"keyValue has 3 values for 2 keys, not a multiple of 2"),
    ("ScalarInterpolator", "", "1 2", r"keyValue has 2 values but key is empty"),
])
def test_surplus_key_values_warn_with_file_and_line(tmp_path, node, key, key_value, message):
    text = x3d(f'\n\n<{node} DEF="p" key="{key}" keyValue="{key_value}"/>')
    with pytest.warns(X3DWarning, match=rf"scene\.x3d:3: {node} 'p'\.keyValue: {message}"):
        load(text, tmp_path)


def test_interpolator_without_keys_sends_no_event():
    scene = x3dtrace.loads(x3d("""
        <TimeSensor DEF="ts" loop="true"/>
        <PositionInterpolator DEF="pi"/>
        <Transform DEF="T" translation="1 2 3"/>
        <ROUTE fromNode="ts" fromField="fraction_changed" toNode="pi" toField="set_fraction"/>
        <ROUTE fromNode="pi" fromField="value_changed" toNode="T" toField="translation"/>"""))
    assert_allclose(value(scene, 0.5, "T", "translation"), (1, 2, 3))


def test_frames_depend_on_time_alone():
    scene = x3dtrace.loads(CASCADE)
    times = [0.3, 3.7, 1.1, 0.3, 2.0, 3.7]
    results = [value(scene, t, "A", "translation") for t in times]
    assert_allclose(results[0], results[3])
    assert_allclose(results[1], results[5])
    assert math.isclose(results[4][2], 15.0)


def test_events_into_a_time_sensor_warn_that_they_are_not_followed(tmp_path):
    # Sensors are closed-form functions of t and their file values: an event into one
    # (here enabled, from a BooleanSequencer) cannot change what it sends, so say so.
    text = x3d("""
<TimeSensor DEF="a" loop="true"/><BooleanSequencer DEF="bs" key="0 0.5" keyValue="true false"/>
<TimeSensor DEF="b" cycleInterval="4" loop="true"/><Material DEF="m"/>
<ROUTE fromNode="a" fromField="fraction_changed" toNode="bs" toField="set_fraction"/>
<ROUTE fromNode="bs" fromField="value_changed" toNode="b" toField="set_enabled"/>
<ROUTE fromNode="b" fromField="fraction_changed" toNode="m" toField="shininess"/>""")
    with pytest.warns(X3DWarning, match=r"scene\.x3d:5: ROUTE\.toField: events into TimeSensor "
                                        r"fields are not followed: TimeSensor 'b'\.enabled"):
        scene = load(text, tmp_path)
    assert value(scene, 0.75, "m", "shininess") == 0.1875         # b still runs
