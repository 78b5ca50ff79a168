"""Interactive sensors and sound (issue 8): accepted and ignored without a warning,
declared with their standard fields so ROUTEs from and to them validate, and
rendering exactly as the same scene without them."""

import warnings

import numpy as np
import pytest

import x3dtrace
from tests.conftest import x3d
from x3dtrace.model.nodes import REGISTRY, Access

IGNORED = ("TouchSensor", "PlaneSensor", "SphereSensor", "CylinderSensor", "KeySensor",
           "StringSensor", "TransformSensor", "Sound", "AudioClip")
#: Sensors that need no user: evaluated from the camera and the scene (issue 16,
#: tests/features/test_time_events.py); in SENSORS below none of them is triggered.
NO_USER = ("ProximitySensor", "VisibilitySensor", "LoadSensor")

SHAPE = ('<Transform DEF="T"><Shape><Appearance><Material diffuseColor="0.7 0.4 0.2"/>'
         '</Appearance><Box/></Shape></Transform><Anchor DEF="A"/>')
SENSORS = (
    '<Group><TouchSensor DEF="touch" description="click"/><PlaneSensor DEF="plane" '
    'maxPosition="1 1"/><SphereSensor DEF="sphere"/><CylinderSensor DEF="cyl" diskAngle="0.3"/>'
    '</Group><ProximitySensor DEF="prox" size="10 10 10"/>'
    '<VisibilitySensor DEF="vis" size="1 1 1"/><KeySensor DEF="keys"/>'
    '<StringSensor DEF="text"/><LoadSensor DEF="load" timeOut="5"/>'
    '<TransformSensor DEF="ts" size="2 2 2"/>'
    '<Sound DEF="snd" location="0 1 0" maxFront="20"><AudioClip DEF="clip" url=\'"a.wav"\' '
    'loop="true"/></Sound><BooleanToggle DEF="toggle"/>'
    '<ROUTE fromNode="plane" fromField="translation_changed" toNode="T" toField="set_translation"/>'
    '<ROUTE fromNode="sphere" fromField="rotation_changed" toNode="T" toField="rotation"/>'
    '<ROUTE fromNode="cyl" fromField="rotation_changed" toNode="T" toField="set_rotation"/>'
    '<ROUTE fromNode="prox" fromField="position_changed" toNode="T" toField="set_scale"/>'
    '<ROUTE fromNode="touch" fromField="isOver" toNode="toggle" toField="set_boolean"/>'
    '<ROUTE fromNode="toggle" fromField="toggle" toNode="touch" toField="enabled"/>'
    '<ROUTE fromNode="keys" fromField="keyPress" toNode="A" toField="description"/>'
    '<ROUTE fromNode="text" fromField="enteredText" toNode="A" toField="set_description"/>'
    '<ROUTE fromNode="vis" fromField="isActive" toNode="load" toField="enabled"/>'
    '<ROUTE fromNode="clip" fromField="isActive" toNode="snd" toField="enabled"/>')


def test_sensors_load_without_warnings_and_change_nothing():
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        with_sensors = x3dtrace.loads(x3d(SHAPE + SENSORS)).render(40, 30)
    assert [str(w.message) for w in caught] == []
    without = x3dtrace.loads(x3d(SHAPE)).render(40, 30)
    assert np.array_equal(with_sensors, without)
    assert with_sensors.max() > 0


@pytest.mark.parametrize("name", IGNORED)
def test_declared_as_accepted_and_ignored(name):
    node_type = REGISTRY[name]
    assert node_type.roles == frozenset({"sensor"})
    assert node_type.supported


@pytest.mark.parametrize("name", NO_USER)
def test_sensors_that_need_no_user_are_declared_as_evaluated(name):
    node_type = REGISTRY[name]
    assert node_type.roles == frozenset({"sensor", "autosensor"})
    assert node_type.supported


def test_output_fields_cannot_be_set_and_bad_routes_fail():
    """isActive is outputOnly: an attribute warns; a ROUTE into it is an error."""
    spec = REGISTRY["TouchSensor"].field("touchTime")
    assert spec.access is Access.OUT
    with pytest.raises(x3dtrace.X3DError, match="no input field 'isActive'"):
        x3dtrace.loads(x3d('<TouchSensor DEF="a"/><TouchSensor DEF="b"/>'
                           '<ROUTE fromNode="a" fromField="isActive" toNode="b" '
                           'toField="isActive"/>'))
    with pytest.raises(x3dtrace.X3DError, match="type mismatch"):
        x3dtrace.loads(x3d('<TouchSensor DEF="a"/><Transform DEF="t"/>'
                           '<ROUTE fromNode="a" fromField="touchTime" toNode="t" '
                           'toField="translation"/>'))


def _tool(name):
    """Import tools/<name>.py (tools/ is not a package)."""
    import importlib.util
    from pathlib import Path
    path = Path(__file__).resolve().parents[2] / "tools" / f"{name}.py"
    spec = importlib.util.spec_from_file_location(f"x3dtrace_tool_{name}", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_coverage_tool_classifies_the_coverage_scenes():
    from tests.conftest import SCENES
    coverage = _tool("node_coverage")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        sensors = coverage.check(SCENES / "coverage" / "sensors.x3d")
        gaps = coverage.check(SCENES / "coverage" / "still_unsupported.x3d")
    assert sensors["status"] == "rendered" and sensors["nodes"] == {}
    assert gaps["status"] == "warned"
    assert gaps["nodes"] == {"ParticleSystem": "unknown"}
    assert coverage.summary([sensors, gaps])["clean_share"] == 0.5


def test_node_table_derives_status_from_the_declarations():
    table = _tool("node_table")
    status = {name: st for _, name, st in table.rows()}
    assert status["TouchSensor"] == table.IGNORED
    assert status["MetadataString"] == table.IGNORED
    assert status["Text"] == status["Extrusion"] == status["Box"] == table.RENDERED
    assert status["FillProperties"] == table.UNSUPPORTED
    assert status["PhysicalMaterial"] == table.RENDERED
    missing = [n for names in table.undeclared().values() for n in names]
    assert "Layer" in missing and "Text" not in missing and "Billboard" not in missing
