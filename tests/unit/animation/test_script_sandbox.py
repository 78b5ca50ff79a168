"""Scripts from strangers: Math.random follows the scene's content and time (not where
its file lives), and a script that tampers with the runtime's own objects or returns
values nested deeply gets a warning, never a Python error."""

import shutil
import time
import warnings

import pytest

import x3dtrace
from tests.conftest import x3d
from x3dtrace import X3DWarning
from x3dtrace.animation.values import evaluate


def script_scene(fields, code, rest=""):
    return x3d('<Transform DEF="T"><Shape><Sphere/></Shape></Transform>'
               '<TimeSensor DEF="Clock" cycleInterval="4" loop="true"/>'
               f'<Script DEF="S">{fields}<![CDATA[ecmascript:\n{code}\n]]></Script>' + rest)


RANDOM = script_scene(
    '<field name="set_fraction" type="SFFloat" accessType="inputOnly"/>'
    '<field name="position" type="SFVec3f" accessType="outputOnly"/>',
    "function set_fraction(f, ts) {"
    "  position = new SFVec3f(Math.random(), Math.random(), Math.random()); }",
    '<ROUTE fromNode="Clock" fromField="fraction_changed" toNode="S" toField="set_fraction"/>'
    '<ROUTE fromNode="S" fromField="position" toNode="T" toField="set_translation"/>')


def translation(path, t):
    graph = x3dtrace.load(path).graph
    return tuple(evaluate(graph, t).get(graph.defs["T"], "translation"))


def test_math_random_is_the_same_from_another_folder(tmp_path):
    first = tmp_path / "a" / "scene.x3d"
    first.parent.mkdir()
    first.write_text(RANDOM)
    moved = tmp_path / "elsewhere" / "deeper" / "copy.x3d"
    moved.parent.mkdir(parents=True)
    shutil.copy(first, moved)
    a, b = translation(first, 1.5), translation(moved, 1.5)
    assert a == b
    assert len(set(a)) == 3 and all(0 <= v < 1 for v in a)
    assert translation(first, 2.5) != a                    # the time still changes them


@pytest.mark.parametrize("tamper", [
    "JSON.stringify = function () { return '{\"oops\": 1}'; };",
    "JSON.parse = function () { return 42; };",
    "function __collect() { return 'not json'; }",
    "__collect = function () { return '[1, 2'; };",
    "Object.defineProperty(globalThis, '__deliver', {value: () => 7});",
    "Object.prototype.toJSON = function () { return 'x'; };",
    "Array.prototype.push = function () { throw new Error('no push'); };",
])
def test_a_script_tampering_with_the_runtime_gets_a_warning(tmp_path, tamper):
    path = tmp_path / "scene.x3d"
    path.write_text(script_scene(
        '<field name="set_fraction" type="SFFloat" accessType="inputOnly"/>'
        '<field name="position" type="SFVec3f" accessType="outputOnly"/>',
        tamper + "\nfunction set_fraction(f) { position = new SFVec3f(f, 0, 0); }",
        '<ROUTE fromNode="Clock" fromField="fraction_changed" toNode="S" '
        'toField="set_fraction"/>'
        '<ROUTE fromNode="S" fromField="position" toNode="T" toField="set_translation"/>'))
    with warnings.catch_warnings(record=True) as record:   # never a Python error
        warnings.simplefilter("always", X3DWarning)
        scene = x3dtrace.load(path)
        value = evaluate(scene.graph, 1.0).get(scene.graph.defs["T"], "translation")
        scene.render(4, 4, time=1.0)
    messages = [str(w.message) for w in record if issubclass(w.category, X3DWarning)]
    if tuple(value) != (0.25, 0.0, 0.0):                   # the event was lost: said so
        assert any("scene.x3d" in m and "Script 'S'" in m for m in messages), messages


def test_json_replaced_by_the_script_does_not_reach_the_events(tmp_path):
    path = tmp_path / "scene.x3d"
    path.write_text(script_scene(
        '<field name="set_fraction" type="SFFloat" accessType="inputOnly"/>'
        '<field name="position" type="SFVec3f" accessType="outputOnly"/>',
        "JSON.stringify = () => 'null'; JSON.parse = () => null;\n"
        "function set_fraction(f) { position = new SFVec3f(f, 2, 3); }",
        '<ROUTE fromNode="Clock" fromField="fraction_changed" toNode="S" '
        'toField="set_fraction"/>'
        '<ROUTE fromNode="S" fromField="position" toNode="T" toField="set_translation"/>'))
    graph = x3dtrace.load(path).graph
    assert tuple(evaluate(graph, 1.0).get(graph.defs["T"], "translation")) == (0.25, 2, 3)


def test_a_deeply_nested_result_is_a_warning(tmp_path):
    path = tmp_path / "scene.x3d"
    path.write_text(script_scene(
        '<field name="set_fraction" type="SFFloat" accessType="inputOnly"/>'
        '<field name="keys" type="MFFloat" accessType="outputOnly"/>',
        "function set_fraction(f) { let v = [f]; for (let i = 0; i < 5000; i++) v = [v];"
        " keys = v; }",
        '<ScalarInterpolator DEF="I"/>'
        '<ROUTE fromNode="Clock" fromField="fraction_changed" toNode="S" '
        'toField="set_fraction"/>'
        '<ROUTE fromNode="S" fromField="keys" toNode="I" toField="set_key"/>'))
    graph = x3dtrace.load(path).graph
    with pytest.warns(X3DWarning, match=r"scene\.x3d:\d+: Script 'S'"):
        evaluate(graph, 1.0)


# -- the time limit holds inside one regular expression or one BigInt operation ----------------
@pytest.fixture
def short_limit(monkeypatch):
    """A 0.3 s call limit and 0.3 s of grace, in a fresh sandbox process."""
    from x3dtrace.animation import script

    monkeypatch.setattr(script, "TIME_LIMIT_S", 0.3)
    monkeypatch.setattr(script, "WATCHDOG_GRACE_S", 0.3)
    script._shutdown()
    yield
    script._shutdown()                                  # the next test's limits are its own


HANG = {
    "regex": 'const ok = /(a+)+$/.test("a".repeat(40) + "!");',
    "bigint": "let x = 3n; for (let i = 0; i < 40; i++) x = x * x;",
}


@pytest.mark.parametrize("kind", sorted(HANG))
def test_a_call_stuck_inside_one_operation_is_stopped(tmp_path, short_limit, kind):
    path = tmp_path / "scene.x3d"
    path.write_text(script_scene(
        '<field name="set_fraction" type="SFFloat" accessType="inputOnly"/>'
        '<field name="position" type="SFVec3f" accessType="outputOnly"/>',
        f"function set_fraction(f) {{ {HANG[kind]} position = new SFVec3f(f, 0, 0); }}",
        '<ROUTE fromNode="Clock" fromField="fraction_changed" toNode="S" '
        'toField="set_fraction"/>'
        '<ROUTE fromNode="S" fromField="position" toNode="T" toField="set_translation"/>'
        # A second script, in the same sandbox process: it still sends its events.
        '<Transform DEF="U"/><Script DEF="Other"><field name="set_fraction" type="SFFloat" '
        'accessType="inputOnly"/><field name="out" type="SFVec3f" accessType="outputOnly"/>'
        '<![CDATA[ecmascript:\nfunction set_fraction(f) { out = new SFVec3f(0, f, 0); }\n]]>'
        '</Script><ROUTE fromNode="Clock" fromField="fraction_changed" toNode="Other" '
        'toField="set_fraction"/><ROUTE fromNode="Other" fromField="out" toNode="U" '
        'toField="set_translation"/>'))
    graph = x3dtrace.load(path).graph
    start = time.perf_counter()
    with pytest.warns(X3DWarning, match=r"scene\.x3d:1: Script 'S'\.url: script error in "
                                        r"set_fraction\(\): ran longer than 0\.3 s"):
        values = evaluate(graph, 1.0)
    assert time.perf_counter() - start < 3
    assert tuple(values.get(graph.defs["T"], "translation")) == (0, 0, 0)
    assert tuple(values.get(graph.defs["U"], "translation")) == (0, 0.25, 0)


def test_many_runaway_scripts_share_one_budget_per_frame(tmp_path, short_limit, monkeypatch):
    from x3dtrace.animation import script

    monkeypatch.setattr(script, "FRAME_BUDGET_S", 0.5)
    scripts = "".join(
        f'<Script DEF="Loop{i}"><field name="set_fraction" type="SFFloat" '
        'accessType="inputOnly"/><![CDATA[ecmascript:\nfunction set_fraction(f) '
        '{ while (true) {} }\n]]></Script><ROUTE fromNode="Clock" fromField="fraction_changed" '
        f'toNode="Loop{i}" toField="set_fraction"/>' for i in range(20))
    path = tmp_path / "scene.x3d"
    path.write_text(script_scene("", "", scripts))
    graph = x3dtrace.load(path).graph
    start = time.perf_counter()
    with warnings.catch_warnings(record=True) as record:
        warnings.simplefilter("always", X3DWarning)
        evaluate(graph, 1.0)
    elapsed = time.perf_counter() - start
    messages = [str(w.message) for w in record]
    assert any("past the budget of 0.5 s for one frame" in m for m in messages), messages
    assert elapsed < 2.5                   # 20 × 0.3 s = 6 s without the frame budget
