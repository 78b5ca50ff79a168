"""What real files contain and browsers tolerate (found by running tools/node_coverage.py
on the Castle Game Engine demo models): routes to nodes x3dtrace does not know,
unavailable EXTERNPROTOs, matrix field types, out-of-range material values, very
long Classic files."""

import pytest
from numpy.testing import assert_allclose

import x3dtrace
from tests.conftest import x3d
from x3dtrace import X3DError, X3DWarning


def messages_of(record):
    return [str(w.message) for w in record]


def test_routes_and_uses_of_an_unknown_node_are_dropped_with_a_warning():
    text = x3d('<Logger DEF="L"/><TimeSensor DEF="ts" loop="true"/>'
               '<Transform DEF="T"><Shape><Box/></Shape></Transform>'
               '<Group><Logger USE="L"/></Group>'
               '<ROUTE fromNode="ts" fromField="fraction_changed" toNode="L" toField="write"/>')
    with pytest.warns(X3DWarning) as record:
        scene = x3dtrace.loads(text)
    messages = messages_of(record)
    assert any("unknown node: <Logger> ignored" in m for m in messages)
    assert any("ROUTE ts.fraction_changed TO L.write ignored: 'L' was not loaded" in m
               for m in messages)
    assert scene.render(16, 16).max() > 0                 # the rest still renders
    # A ROUTE naming a DEF that never existed stays an error (a typo, not a gap).
    with pytest.raises(X3DError, match="no node DEF 'Nope'"):
        x3dtrace.loads(text.replace('toNode="L"', 'toNode="Nope"'))


def test_unavailable_extern_proto_in_classic_file(tmp_path):
    (tmp_path / "a.x3dv").write_text(
        '#X3D V3.3 utf8\n'
        'EXTERNPROTO Nav [ inputOutput SFFloat speed ] "urn:castle-engine.org:Nav"\n'
        'DEF N Nav { speed 2 }\n'
        'DEF ts TimeSensor { loop TRUE }\n'
        'Shape { geometry Box {} }\n'
        'ROUTE ts.fraction_changed TO N.speed\n')
    with pytest.warns(X3DWarning) as record:
        scene = x3dtrace.load(tmp_path / "a.x3dv")
    messages = messages_of(record)
    assert any("a.x3dv:2: ExternProtoDeclare 'Nav'.url: no prototype file found" in m
               for m in messages)
    assert any("ProtoInstance 'Nav' ignored" in m for m in messages)
    assert any("ROUTE ts.fraction_changed TO N.speed ignored" in m for m in messages)
    assert len(scene.graph.roots) == 2                     # the TimeSensor and the Shape


@pytest.mark.parametrize("ftype, value, shape", [
    ("SFMatrix3f", "1 0 0 0 1 0 0 0 1", (9,)), ("SFMatrix4d", " ".join(["0"] * 16), (16,)),
    ("MFMatrix4f", " ".join(["1"] * 32), (2, 16)), ("SFVec4d", "1 2 3 4", (4,)),
    ("MFVec2d", "1 2 3 4", (2, 2))])
def test_matrix_and_double_vector_fields_in_prototypes(ftype, value, shape):
    text = x3d(f'<ProtoDeclare name="P"><ProtoInterface><field name="m" type="{ftype}" '
               f'accessType="initializeOnly" value="{value}"/></ProtoInterface>'
               '<ProtoBody><Group/></ProtoBody></ProtoDeclare><ProtoInstance name="P"/>')
    from x3dtrace.model.fields import BY_NAME
    assert BY_NAME[ftype].parse(value).shape == shape
    x3dtrace.loads(text)                                   # loads without an error


def test_castle_shading_field_is_a_string():
    text = x3d('<Shape shading="PHONG"><Box/></Shape>')
    x3dtrace.loads(text).render(8, 8)


def test_out_of_range_shininess_is_clamped_with_a_warning():
    scene = '<DirectionalLight direction="0 0 -1"/><Shape><Sphere/><Appearance>' \
            '<Material shininess="{}" specularColor="1 1 1"/></Appearance></Shape>'
    with pytest.warns(X3DWarning, match=r"Material\.shininess: must be in \[0, 1\], got 50; "
                                        r"1 is used"):
        over = x3dtrace.loads(x3d(scene.format(50))).render(21, 21)
    assert_allclose(over, x3dtrace.loads(x3d(scene.format(1))).render(21, 21), rtol=0, atol=0)


def test_classic_file_longer_than_65535_lines(tmp_path):
    lines = ["#X3D V3.3 utf8"] + ["# filler"] * 70000 + ["Shape { geometry Box {} }",
                                                         "Shape { geometry Boxx {} }"]
    (tmp_path / "long.x3dv").write_text("\n".join(lines) + "\n")
    with pytest.warns(X3DWarning, match="Boxx"):
        scene = x3dtrace.load(tmp_path / "long.x3dv")
    assert len(scene.graph.roots) == 2


def test_def_inside_an_unknown_node_can_be_used_elsewhere():
    text = x3d('<ImageBackground><PixelTexture DEF="PT" image="1 1 3 0xFF0000"/>'
               '</ImageBackground>'
               '<Viewpoint position="0 0 3"/><NavigationInfo headlight="false"/>'
               '<Shape><Appearance><PixelTexture USE="PT"/></Appearance><Box/></Shape>')
    with pytest.warns(X3DWarning, match="unknown node: <ImageBackground> ignored"):
        image = x3dtrace.loads(text).render(9, 9)
    assert_allclose(image[4, 4], [1, 0, 0])         # unlit, textured red by the PixelTexture


def test_route_through_an_import_that_found_nothing_is_dropped(tmp_path):
    (tmp_path / "lib.x3d").write_text(x3d('<Transform DEF="A"/>'))      # exports nothing
    text = x3d('<Inline DEF="I" url=\'"lib.x3d"\'/><IMPORT inlineDEF="I" importedDEF="A"/>'
               '<TimeSensor DEF="ts" loop="true"/>'
               '<PositionInterpolator DEF="p" key="0 1" keyValue="0 0 0 1 1 1"/>'
               '<ROUTE fromNode="p" fromField="value_changed" toNode="A" '
               'toField="set_translation"/>')
    with pytest.warns(X3DWarning) as record:
        x3dtrace.loads(text, base_dir=tmp_path)
    messages = messages_of(record)
    assert any("exports no 'A'" in m for m in messages)
    assert any("ROUTE p.value_changed TO A.set_translation ignored" in m for m in messages)
