"""Script nodes with ECMAScript (ISO/IEC 19775-1 29, ISO/IEC 19777-1), run in QuickJS.

Reference values come from the formulas the scripts implement (a circle, a
rotation), computed here with numpy, and from the standard's rules for
events: an inputOnly field calls the function of its name with (value,
timestamp), outputs assigned in a call are sent when it returns,
``initialize()`` runs before the first events, ``eventsProcessed()`` after a
timestamp's events.
"""

import math
import warnings

import numpy as np
import pytest
from numpy.testing import assert_allclose

import x3dtrace
from tests.conftest import SCENES, x3d
from x3dtrace.animation import script
from x3dtrace.animation.values import evaluate

COVERAGE = SCENES / "coverage"


def script_scene(fields: str, code: str, rest: str = "", attrs: str = "") -> str:
    """A scene with a Transform 'T', a 4 s TimeSensor 'Clock' and a Script 'S'."""
    return x3d('<Transform DEF="T"><Shape><Sphere/></Shape></Transform>'
               '<TimeSensor DEF="Clock" cycleInterval="4" loop="true"/>'
               f'<Script DEF="S" {attrs}>{fields}<![CDATA[ecmascript:\n{code}\n]]></Script>'
               + rest)


def field(scene, def_name, name, t):
    graph = scene.graph
    return evaluate(graph, t).get(graph.defs[def_name], name)


# -- the scenes written for it -----------------------------------------------------------
@pytest.mark.parametrize("path", ["script_orbit.x3d", "script_orbit.x3dv"])
@pytest.mark.parametrize("t", [0.0, 1.0, 2.5, 3.3, 9.7])
def test_orbit_script_follows_the_circle(path, t):
    scene = x3dtrace.load(COVERAGE / path)
    f = (t % 4) / 4                          # TimeSensor fraction, cycleInterval 4, loop
    expected = [2 * math.cos(2 * math.pi * f), 2 * math.sin(2 * math.pi * f), 0]
    assert_allclose(field(scene, "Ball", "translation", t), expected, atol=1e-6)
    # initialize() set the Material through the SFNode field (directOutput TRUE).
    assert_allclose(field(scene, "Paint", "diffuseColor", t), [0, 1, 0])


def test_orbit_script_moves_the_rendered_sphere():
    scene = x3dtrace.load(COVERAGE / "script_orbit.x3d")
    width, height = 160, 120
    result = scene.render_result(width, height, time=1.0)    # fraction 0.25: at (0, 2, 0)
    image = result.color
    green = image[..., 1] > 0.2
    assert not (image[..., 0] > 0.05).any()               # red replaced by green everywhere
    ys, xs = np.nonzero(green)
    camera = result.frame.camera
    px, py, _ = camera.project(np.array([[0.0, 2.0, 0.0]]), width, height)
    # Sphere centroid vs the projected centre (a perspective sphere's centroid is off
    # the projected centre by well under a pixel at this size).
    assert abs(xs.mean() + 0.5 - px[0]) < 0.5 and abs(ys.mean() + 0.5 - py[0]) < 1.0


def test_script_from_a_local_js_file_with_events_processed():
    scene = x3dtrace.load(COVERAGE / "script_file.x3d")
    graph = scene.graph
    for t in (0.5, 3.0, 7.9):
        f = (t % 8) / 8
        values = evaluate(graph, t)
        rotation = values.get(graph.defs["Spin"], "rotation")
        assert_allclose(rotation, [0, 1, 0, 2 * math.pi * f], atol=1e-12)
        assert values.get(graph.defs["Pick"], "whichChoice") == math.floor(f * 4)
        # stamp is set in eventsProcessed() from Browser.getCurrentTime().
        from x3dtrace.animation.events import cascade
        log = {}
        cascade(graph, t, log=log)
        assert log[(graph.defs["Spinner"].serial, "stamp")] == t


def test_frames_in_any_order_give_the_same_values():
    scene = x3dtrace.load(COVERAGE / "script_orbit.x3d")
    times = [3.3, 0.2, 1.0, 3.3, 0.2]
    got = [field(scene, "Ball", "translation", t) for t in times]
    fresh = [field(x3dtrace.load(COVERAGE / "script_orbit.x3d"), "Ball", "translation", t)
             for t in times]
    for a, b in zip(got, fresh):
        assert_allclose(a, b, rtol=0, atol=0)
    assert_allclose(got[0], got[3], rtol=0, atol=0)


def test_random_and_date_follow_the_scene_clock():
    text = script_scene(
        '<field name="set_fraction" type="SFFloat" accessType="inputOnly"/>'
        '<field name="position" type="SFVec3f" accessType="outputOnly"/>',
        "function set_fraction(f, ts) {"
        "  position = new SFVec3f(Math.random(), Date.now() / 1000, new Date().getTime());"
        "}",
        '<ROUTE fromNode="Clock" fromField="fraction_changed" toNode="S" toField="set_fraction"/>'
        '<ROUTE fromNode="S" fromField="position" toNode="T" toField="set_translation"/>')
    a = field(x3dtrace.loads(text), "T", "translation", 1.5)
    b = field(x3dtrace.loads(text), "T", "translation", 1.5)
    c = field(x3dtrace.loads(text), "T", "translation", 2.5)
    assert_allclose(a, b, rtol=0, atol=0)                  # same frame, same numbers
    assert a[0] != c[0] and 0 <= a[0] < 1
    assert a[1] == 1.5 and c[1] == 2.5 and a[2] == 1500.0


# -- the binding's value classes against numpy ----------------------------------------
def rodrigues(axis, angle, v):
    axis = np.asarray(axis, float) / np.linalg.norm(axis)
    return (v * math.cos(angle) + np.cross(axis, v) * math.sin(angle)
            + axis * axis.dot(v) * (1 - math.cos(angle)))


def run_js(expression: str):
    """Evaluate ``expression`` in a script's context; its JSON value."""
    text = script_scene('<field name="out" type="MFFloat" accessType="outputOnly"/>',
                        f"function initialize() {{ out = new MFFloat(...[].concat({expression})); }}",
                        '<ScalarInterpolator DEF="I"/>'
                        '<ROUTE fromNode="S" fromField="out" toNode="I" toField="set_key"/>')
    scene = x3dtrace.loads(text)
    return np.asarray(field(scene, "I", "key", 0.0))


def test_rotation_and_vector_methods_match_numpy():
    v = np.array([0.3, -1.2, 2.0])
    a1, ang1, a2, ang2 = [1, 2, 3], 0.7, [-2, 0.5, 1], 2.1
    js_v = "new SFVec3f(0.3, -1.2, 2.0)"
    r1, r2 = f"new SFRotation(1, 2, 3, {ang1})", f"new SFRotation(-2, 0.5, 1, {ang2})"
    assert_allclose(run_js(f"{r1}.multVec({js_v}).toJSON()"), rodrigues(a1, ang1, v), atol=1e-12)
    # multiply composes "this, then the argument" (X_ITE's and the VRML binding's order).
    expected = rodrigues(a2, ang2, rodrigues(a1, ang1, v))
    assert_allclose(run_js(f"{r1}.multiply({r2}).multVec({js_v}).toJSON()"), expected,
                    atol=1e-12)
    assert_allclose(run_js(f"{r1}.inverse().multVec({r1}.multVec({js_v})).toJSON()"), v,
                    atol=1e-12)
    # The rotation from one vector to another turns the first onto the second.
    to = np.array([1.0, 1.0, 0.0])
    got = run_js(f"new SFRotation({js_v}, new SFVec3f(1, 1, 0)).multVec({js_v}).toJSON()")
    assert_allclose(got, to / np.linalg.norm(to) * np.linalg.norm(v), atol=1e-12)
    # slerp halfway about one axis is the half angle.
    assert_allclose(run_js("new SFRotation(0,0,1,0).slerp(new SFRotation(0,0,1,2), 0.5).toJSON()"),
                    [0, 0, 1, 1], atol=1e-12)
    w = np.array([4.0, 0.0, -1.0])
    assert_allclose(run_js(f"{js_v}.cross(new SFVec3f(4, 0, -1)).toJSON()"), np.cross(v, w))
    assert_allclose(run_js(f"[{js_v}.dot(new SFVec3f(4, 0, -1)), {js_v}.length()]"),
                    [v.dot(w), np.linalg.norm(v)])
    assert_allclose(run_js(f"{js_v}.normalize().toJSON()"), v / np.linalg.norm(v))
    assert_allclose(run_js(f"[{js_v}[0], {js_v}[2]]"), [0.3, 2.0])


def test_mf_fields_in_and_out():
    text = script_scene(
        '<field name="points" type="MFVec3f" accessType="initializeOnly" value="1 2 3 4 5 6"/>'
        '<field name="out" type="MFVec3f" accessType="outputOnly"/>',
        "function initialize() {"
        "  out = points.map(p => p.multiply(2));"   # a plain Array of SFVec3f is accepted
        "  out.push(new SFVec3f(points.length, 0, 0));"
        "}",
        '<Shape><PointSet><Coordinate DEF="C"/></PointSet></Shape>'
        '<ROUTE fromNode="S" fromField="out" toNode="C" toField="set_point"/>')
    got = field(x3dtrace.loads(text), "C", "point", 0.0)
    assert_allclose(got, [[2, 4, 6], [8, 10, 12], [2, 0, 0]])


def test_node_fields_read_through_sfnode_fields_see_this_frames_values():
    # The script reads T.translation after the interpolator moved it at this timestamp,
    # and writes its double into U (directOutput).
    text = x3d(
        '<Transform DEF="T"/><Transform DEF="U"/>'
        '<TimeSensor DEF="Clock" cycleInterval="4" loop="true"/>'
        '<PositionInterpolator DEF="P" key="0 1" keyValue="0 0 0 4 0 0"/>'
        '<Script DEF="S" directOutput="true">'
        '<field name="tick" type="SFVec3f" accessType="inputOnly"/>'
        '<field name="t" type="SFNode" accessType="initializeOnly"><Transform USE="T"/></field>'
        '<field name="u" type="SFNode" accessType="initializeOnly"><Transform USE="U"/></field>'
        '<![CDATA[ecmascript:\nfunction tick(f) { u.translation = t.translation.multiply(2);'
        ' u.scale = new SFVec3f(1, 1, t.getNodeName() === "T" ? 5 : 0); }\n]]></Script>'
        '<ROUTE fromNode="Clock" fromField="fraction_changed" toNode="P" toField="set_fraction"/>'
        '<ROUTE fromNode="P" fromField="value_changed" toNode="T" toField="set_translation"/>'
        '<ROUTE fromNode="T" fromField="translation_changed" toNode="S" toField="tick"/>')
    scene = x3dtrace.loads(text)
    assert_allclose(field(scene, "U", "translation", 1.0), [2, 0, 0])   # 2 × (1, 0, 0)
    assert_allclose(field(scene, "U", "scale", 1.0), [1, 1, 5])


def test_script_inside_a_prototype_body():
    text = x3d(
        '<ProtoDeclare name="Mover"><ProtoInterface>'
        '<field name="speed" type="SFFloat" accessType="initializeOnly" value="1"/>'
        '</ProtoInterface><ProtoBody>'
        '<Transform DEF="Body"><Shape><Box/></Shape></Transform>'
        '<TimeSensor DEF="Clock" cycleInterval="1" loop="true"/>'
        '<Script DEF="S"><field name="speed" type="SFFloat" accessType="initializeOnly"/>'
        '<field name="set_fraction" type="SFFloat" accessType="inputOnly"/>'
        '<field name="pos" type="SFVec3f" accessType="outputOnly"/>'
        '<IS><connect nodeField="speed" protoField="speed"/></IS>'
        '<![CDATA[ecmascript:\nfunction set_fraction(f, ts) { pos = new SFVec3f(speed * ts, 0, 0); }\n]]>'
        '</Script>'
        '<ROUTE fromNode="Clock" fromField="fraction_changed" toNode="S" toField="set_fraction"/>'
        '<ROUTE fromNode="S" fromField="pos" toNode="Body" toField="set_translation"/>'
        '</ProtoBody></ProtoDeclare>'
        '<ProtoInstance DEF="A" name="Mover"><fieldValue name="speed" value="3"/></ProtoInstance>'
        '<ProtoInstance DEF="B" name="Mover"/>')
    scene = x3dtrace.loads(text)
    values = evaluate(scene.graph, 0.5)
    a, b = scene.graph.defs["A"], scene.graph.defs["B"]          # the instances' Transforms
    assert_allclose(values.get(a, "translation"), [1.5, 0, 0])
    assert_allclose(values.get(b, "translation"), [0.5, 0, 0])


# -- errors and limits ----------------------------------------------------------------------
def warnings_of(text, t=1.0, **kwargs):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        scene = x3dtrace.loads(text, **kwargs)
        values = evaluate(scene.graph, t)
    return scene, values, [str(w.message) for w in caught]


ROUTED = ('<ROUTE fromNode="Clock" fromField="fraction_changed" toNode="S" toField="set_fraction"/>'
          '<ROUTE fromNode="S" fromField="position" toNode="T" toField="set_translation"/>')
FIELDS = ('<field name="set_fraction" type="SFFloat" accessType="inputOnly"/>'
          '<field name="position" type="SFVec3f" accessType="outputOnly"/>')


def test_syntax_error_names_file_line_node_and_field():
    code = "function set_fraction(f) {\n  var x = (;\n}"
    scene, values, messages = warnings_of(script_scene(FIELDS, code, ROUTED))
    # Line 1 of the CDATA holds "ecmascript:", so the bad line is the document's line 1 + 2
    # (x3d() writes everything on one line).
    assert any(m.startswith("<string>:3: Script 'S'.url: script does not compile: SyntaxError")
               for m in messages), messages
    assert_allclose(values.get(scene.graph.defs["T"], "translation"), [0, 0, 0])


def test_runtime_error_is_a_warning_with_the_line_and_the_call():
    code = "function set_fraction(f) {\n\n  position = new SFVec3f(f, nothing, 0);\n}"
    _, _, messages = warnings_of(script_scene(FIELDS, code, ROUTED))
    assert any(m.startswith("<string>:4: Script 'S'.url: script error in set_fraction(): "
                            "ReferenceError") for m in messages), messages


def test_nan_from_a_script_never_reaches_a_field():
    code = "function set_fraction(f) { position = new SFVec3f(0/0, 1, Infinity); }"
    scene, values, messages = warnings_of(script_scene(FIELDS, code, ROUTED))
    assert any("NaN or infinite" in m and "event dropped" in m for m in messages)
    assert_allclose(values.get(scene.graph.defs["T"], "translation"), [0, 0, 0])


def test_endless_loop_is_stopped(monkeypatch):
    monkeypatch.setattr(script, "TIME_LIMIT_S", 0.2)
    code = "function set_fraction(f) { while (true) {} }"
    _, _, messages = warnings_of(script_scene(FIELDS, code, ROUTED))
    assert any("ran longer than 0.2 s and was stopped" in m for m in messages), messages


def test_memory_is_bounded(monkeypatch):
    monkeypatch.setattr(script, "MEMORY_LIMIT_BYTES", 32 << 20)
    code = "function set_fraction(f) { var a = []; while (true) a.push(new Array(1e5).fill(f)); }"
    _, _, messages = warnings_of(script_scene(FIELDS, code, ROUTED))
    assert any("out of memory (the limit is 32 MiB)" in m for m in messages), messages


def test_unsupported_browser_call_says_so():
    code = "function set_fraction(f) { Browser.createX3DFromString('<X3D/>'); }"
    _, _, messages = warnings_of(script_scene(FIELDS, code, ROUTED))
    assert any("Browser.createX3DFromString is not available in x3dtrace" in m
               for m in messages), messages


def test_script_has_no_file_network_or_module_access():
    code = ("function set_fraction(f) { position = new SFVec3f("
            "typeof require, typeof std, typeof os); }")
    # typeof gives strings, which are not numbers: check each name separately instead.
    for name in ("require", "std", "os", "fetch", "XMLHttpRequest", "process"):
        code = (f"function set_fraction(f) {{ position = new SFVec3f("
                f"typeof {name} === 'undefined' ? 1 : 0, 0, 0); }}")
        scene, values, _ = warnings_of(script_scene(FIELDS, code, ROUTED))
        assert_allclose(values.get(scene.graph.defs["T"], "translation"), [1, 0, 0]), name
    code = ("function set_fraction(f) { import('os').then(() => {}, () => {}); "
            "position = new SFVec3f(2, 0, 0); }")
    scene, values, _ = warnings_of(script_scene(FIELDS, code, ROUTED))
    assert_allclose(values.get(scene.graph.defs["T"], "translation"), [2, 0, 0])


def test_js_file_outside_the_scene_folder_is_refused(tmp_path):
    inner = tmp_path / "scene"
    inner.mkdir()
    (tmp_path / "evil.js").write_text("function initialize() {}")
    text = x3d('<Script DEF="S" url=\'"../evil.js"\'/>')
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        x3dtrace.loads(text, base_dir=str(inner))
    messages = [str(w.message) for w in caught]
    assert any("no ECMAScript source found" in m for m in messages), messages
    assert any("outside" in m or "escapes" in m for m in messages), messages


def test_direct_output_false_does_not_write_nodes():
    text = x3d('<Transform DEF="T"/><Script DEF="S">'
               '<field name="t" type="SFNode" accessType="initializeOnly"><Transform USE="T"/></field>'
               '<![CDATA[ecmascript:\nfunction initialize() { t.translation = new SFVec3f(1,2,3); }\n]]>'
               '</Script>')
    scene, values, messages = warnings_of(text)
    assert any("directOutput is FALSE" in m for m in messages), messages
    assert_allclose(values.get(scene.graph.defs["T"], "translation"), [0, 0, 0])


def test_a_script_cannot_make_a_node_its_own_descendant():
    # Found by fuzzing: Group.children = [the Group] made traversal recurse forever.
    text = x3d('<Group DEF="G"><Shape><Box/></Shape></Group>'
               '<Script DEF="S" directOutput="true">'
               '<field name="g" type="SFNode" accessType="initializeOnly"><Group USE="G"/></field>'
               '<![CDATA[ecmascript:\nfunction initialize() { g.children.push(g); }\n]]></Script>')
    scene, values, messages = warnings_of(text)
    assert any("would make Group 'G' its own descendant" in m for m in messages), messages
    assert len(values.get(scene.graph.defs["G"], "children")) == 1
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", x3dtrace.X3DWarning)     # the same, at render
        assert scene.render(16, 16).max() > 0
