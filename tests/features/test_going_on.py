"""Going on where browsers go on (issue 16, item 7): a ROUTE naming a field its node
lacks is a warning and is skipped; a Script in another language says which."""

import warnings

import numpy as np
import pytest

import x3dtrace
from tests.conftest import x3d
from x3dtrace import X3DError, X3DWarning
from x3dtrace.animation.values import evaluate

SCENE = """
<TimeSensor DEF="ts" cycleInterval="2" loop="true"/>
<PositionInterpolator DEF="pi" key="0 1" keyValue="0 0 0 4 0 0"/>
<Transform DEF="tr"><Shape><Box/></Shape></Transform>
<ROUTE fromNode="ts" fromField="fraction_changed" toNode="pi" toField="set_fraction"/>
<ROUTE fromNode="pi" fromField="value_changed" toNode="tr" toField="set_translation"/>
"""


@pytest.mark.parametrize("route, message", [
    ('fromNode="ts" fromField="fraction_changed" toNode="pi" toField="set_frac"',
     (r"ROUTE\.toField: PositionInterpolator 'pi' has no input field 'set_frac'; the ROUTE "
      r"is skipped")),
    ('fromNode="ts" fromField="fraction" toNode="pi" toField="set_fraction"',
     (r"ROUTE\.fromField: TimeSensor 'ts' has no output field 'fraction'; the ROUTE is "
      r"skipped")),
    ('fromNode="tr" fromField="colour_changed" toNode="tr" toField="set_translation"',
     r"Transform 'tr' has no output field 'colour_changed'"),
])
def test_route_to_a_missing_field_warns_and_the_rest_works(route, message):
    with pytest.warns(X3DWarning, match=message):
        scene = x3dtrace.loads(x3d(SCENE + f"<ROUTE {route}/>"))
    assert len(scene.graph.routes) == 2                      # the bad one is skipped
    # The rest animates: fraction 0.25 at t = 0.5 → x = 4·0.25 = 1.
    tr = scene.graph.node("tr")
    assert np.allclose(evaluate(scene.graph, 0.5).get(tr, "translation"), [1, 0, 0])
    assert scene.render(16, 12, time=0.5).max() > 0


def test_route_to_a_field_of_the_wrong_access_stays_an_error():
    with pytest.raises(X3DError, match="no input field 'value_changed'"):
        x3dtrace.loads(x3d(SCENE + '<ROUTE fromNode="ts" fromField="fraction_changed" '
                                   'toNode="pi" toField="value_changed"/>'))


CASTLE = """<Transform DEF="tr"/>
<Script DEF="s" url='"castlescript:
function initialize(t) translation := vector(1, 2, 3)"'>
<field name="translation" type="SFVec3f" accessType="outputOnly"/></Script>
<ROUTE fromNode="s" fromField="translation" toNode="tr" toField="set_translation"/>"""


def test_castlescript_is_not_supported_rather_than_a_syntax_error():
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        scene = x3dtrace.loads(x3d(CASTLE))
    messages = [str(w.message) for w in caught]
    assert any("CastleScript is not supported; the Script sends no events" in m
               for m in messages), messages
    assert not any("SyntaxError" in m or "syntax" in m.lower() for m in messages)
    tr = scene.graph.node("tr")
    assert tuple(evaluate(scene.graph, 0.0).get(tr, "translation")) == (0, 0, 0)


def test_another_language_is_named_and_ecmascript_beside_it_is_used():
    other = CASTLE.replace("castlescript:", "lua:")
    with pytest.warns(X3DWarning, match="Lua is not supported"):
        x3dtrace.loads(x3d(other))
    both = CASTLE.replace('"castlescript:', '"castlescript: x" "ecmascript:\n'
                          'function initialize() { translation = new SFVec3f(1, 2, 3); }\n'
                          '" "castlescript:')
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        scene = x3dtrace.loads(x3d(both))
    assert not any("not supported" in str(w.message) for w in caught)
    tr = scene.graph.node("tr")
    assert tuple(evaluate(scene.graph, 0.0).get(tr, "translation")) == (1, 2, 3)
