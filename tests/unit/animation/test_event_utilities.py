"""Event utilities (ISO/IEC 19775-1 30.4): each one's output from its input, through a
chain of ROUTEs from a looping TimeSensor (isActive TRUE at every frame)."""

import pytest

import x3dtrace
from tests.conftest import x3d
from x3dtrace.animation.events import cascade
from x3dtrace.animation.values import evaluate

CHAIN = x3d(
    '<TimeSensor DEF="ts" cycleInterval="4" loop="true"/>'
    '<BooleanFilter DEF="filter"/>'
    '<IntegerTrigger DEF="pick" integerKey="2"/>'
    '<Switch DEF="sw" whichChoice="-1"><Group/><Group/><Group/></Switch>'
    '<TimeTrigger DEF="stamp"/>'
    '<BooleanTrigger DEF="yes"/>'
    '<BooleanToggle DEF="flip" toggle="false"/>'
    '<ROUTE fromNode="ts" fromField="isActive" toNode="filter" toField="set_boolean"/>'
    '<ROUTE fromNode="filter" fromField="inputTrue" toNode="pick" toField="set_boolean"/>'
    '<ROUTE fromNode="pick" fromField="triggerValue" toNode="sw" toField="set_whichChoice"/>'
    '<ROUTE fromNode="filter" fromField="inputTrue" toNode="stamp" toField="set_boolean"/>'
    '<ROUTE fromNode="stamp" fromField="triggerTime" toNode="yes" toField="set_triggerTime"/>'
    '<ROUTE fromNode="yes" fromField="triggerTrue" toNode="flip" toField="set_boolean"/>')


@pytest.mark.parametrize("t", [0.0, 1.25, 7.5])
def test_chain_of_event_utilities(t):
    scene = x3dtrace.loads(CHAIN)
    g = scene.graph
    values = evaluate(g, t)
    # IntegerTrigger sends integerKey when it gets TRUE: the Switch shows child 2.
    assert values.get(g.defs["sw"], "whichChoice") == 2
    log = {}
    cascade(g, t, log=log)
    assert log[(g.defs["filter"].serial, "inputTrue")] is True
    assert log[(g.defs["filter"].serial, "inputNegate")] is False
    assert log[(g.defs["stamp"].serial, "triggerTime")] == t      # the event's timestamp
    assert log[(g.defs["yes"].serial, "triggerTrue")] is True
    # BooleanToggle negates its toggle on TRUE.
    assert values.get(g.defs["flip"], "toggle") is True


def test_inactive_sensor_sends_nothing_down_the_chain():
    # A non-looping sensor that ran from 0 to 4 s: inactive at t = 10, so it sends no
    # isActive event that frame and the Switch keeps its file value.
    scene = x3dtrace.loads(CHAIN.replace('loop="true"', 'loop="false"'))
    g = scene.graph
    assert evaluate(g, 10.0).get(g.defs["sw"], "whichChoice") == -1
