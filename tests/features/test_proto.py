"""Prototypes (ISO/IEC 19775-1 4.4.4): ProtoDeclare, IS/connect, ProtoInstance,
ExternProtoDeclare.  An instance expands at load time into a fresh copy of its
body; its first node is what it is (so it fits a ``geometry`` field).

Reference values: unlit emissive boxes (diffuse 0, no light, no headlight) have
exactly their emissiveColor; box edges are located by the pinhole projection of
camera.py (vertical field of view π/4 on a square image, eye at z = 10).  Most
tests also render a hand-expanded copy of the scene and require the same image.
"""

import math

import numpy as np
import pytest
from numpy.testing import assert_array_equal

import x3dtrace
from tests.conftest import SCENES, x3d
from x3dtrace.loader.xml import load_string

W = H = 101
EYE = 10.0

COLORED_BOX = """
<ProtoDeclare name="ColoredBox">
  <ProtoInterface>
    <field name="size" type="SFVec3f" accessType="initializeOnly" value="2 2 2"/>
    <field name="color" type="SFColor" accessType="inputOutput" value="0.8 0.8 0.8"/>
  </ProtoInterface>
  <ProtoBody>
    <Shape>
      <Box><IS><connect nodeField="size" protoField="size"/></IS></Box>
      <Appearance><Material diffuseColor="0 0 0">
        <IS><connect nodeField="emissiveColor" protoField="color"/></IS>
      </Material></Appearance>
    </Shape>
  </ProtoBody>
</ProtoDeclare>"""

CAMERA = f'<Viewpoint position="0 0 {EYE}"/><NavigationInfo headlight="false"/>'


def plain_box(size, color, x):
    return (f'<Transform translation="{x} 0 0"><Shape><Box size="{size} {size} {size}"/>'
            f'<Appearance><Material diffuseColor="0 0 0" emissiveColor="{color}"/>'
            "</Appearance></Shape></Transform>")


def pixel(x, y, z):
    """The pixel (row, column) whose centre ray passes nearest world point (x, y, z)."""
    t = math.tan(math.pi / 8) * (EYE - z)
    col = int(round((x / t + 1) * W / 2 - 0.5))
    row = int(round((1 - y / t) * H / 2 - 0.5))
    return row, col


def render(text, **kw):
    return x3dtrace.loads(text).render(W, H, **kw)


TWO_BOXES = x3d(COLORED_BOX + CAMERA + """
<Transform translation="-2 0 0"><ProtoInstance name="ColoredBox">
  <fieldValue name="size" value="1 1 1"/><fieldValue name="color" value="1 0 0"/>
</ProtoInstance></Transform>
<Transform translation="2 0 0"><ProtoInstance name="ColoredBox">
  <fieldValue name="size" value="2 2 2"/><fieldValue name="color" value="0 0 1"/>
</ProtoInstance></Transform>""")


def test_two_instances_have_their_own_size_and_colour():
    image = render(TWO_BOXES)
    red, blue = np.array([1, 0, 0]), np.array([0, 0, 1])
    assert_array_equal(image[pixel(-2, 0, 0.5)], red)
    assert_array_equal(image[pixel(-2 + 0.4, 0.4, 0.5)], red)       # inside the unit box
    assert_array_equal(image[pixel(-2 - 0.6, 0, 0.5)], [0, 0, 0])   # beyond its edge
    assert_array_equal(image[pixel(2, 0, 1)], blue)
    assert_array_equal(image[pixel(2 - 0.9, 0.9, 1)], blue)         # inside the size-2 box
    assert_array_equal(image[pixel(2, 1.1, 1)], [0, 0, 0])
    reference = render(x3d(CAMERA + plain_box(1, "1 0 0", -2) + plain_box(2, "0 0 1", 2)))
    assert_array_equal(image, reference)


def test_instances_are_fresh_copies():
    graph = load_string(TWO_BOXES)
    shapes = [root["children"][0] for root in graph.roots[2:]]
    assert all(s.type_name == "Shape" for s in shapes)
    assert shapes[0] is not shapes[1]
    assert shapes[0]["geometry"] is not shapes[1]["geometry"]
    assert tuple(shapes[0]["geometry"]["size"]) == (1, 1, 1)
    assert tuple(shapes[1]["appearance"]["material"]["emissiveColor"]) == (0, 0, 1)


def test_defaults_apply_without_field_values():
    graph = load_string(x3d(COLORED_BOX + '<ProtoInstance name="ColoredBox"/>'))
    shape = graph.roots[0]
    assert tuple(shape["geometry"]["size"]) == (2, 2, 2)
    assert tuple(shape["appearance"]["material"]["emissiveColor"]) == (0.8, 0.8, 0.8)


def test_proto_as_geometry_and_appearance():
    protos = """
<ProtoDeclare name="Slab"><ProtoInterface>
  <field name="width" type="SFVec3f" accessType="initializeOnly" value="1 1 1"/>
</ProtoInterface><ProtoBody>
  <Box><IS><connect nodeField="size" protoField="width"/></IS></Box>
</ProtoBody></ProtoDeclare>
<ProtoDeclare name="Glow"><ProtoInterface>
  <field name="c" type="SFColor" accessType="initializeOnly" value="0 1 0"/>
</ProtoInterface><ProtoBody>
  <Appearance><Material diffuseColor="0 0 0">
    <IS><connect nodeField="emissiveColor" protoField="c"/></IS></Material></Appearance>
</ProtoBody></ProtoDeclare>"""
    image = render(x3d(protos + CAMERA + """<Transform translation="-2 0 0"><Shape>
  <ProtoInstance name="Slab"><fieldValue name="width" value="1 1 1"/></ProtoInstance>
  <ProtoInstance name="Glow"><fieldValue name="c" value="1 0 0"/></ProtoInstance>
</Shape></Transform><Transform translation="2 0 0"><Shape>
  <ProtoInstance name="Slab" containerField="geometry">
    <fieldValue name="width" value="2 2 2"/></ProtoInstance>
  <ProtoInstance name="Glow" containerField="appearance">
    <fieldValue name="c" value="0 0 1"/></ProtoInstance>
</Shape></Transform>"""))
    reference = render(x3d(CAMERA + plain_box(1, "1 0 0", -2) + plain_box(2, "0 0 1", 2)))
    assert_array_equal(image, reference)
    assert_array_equal(image[pixel(-2, 0, 0.5)], [1, 0, 0])


def test_nested_protos_pass_fields_through():
    protos = COLORED_BOX + """
<ProtoDeclare name="Placed"><ProtoInterface>
  <field name="x" type="SFVec3f" accessType="initializeOnly" value="0 0 0"/>
  <field name="tint" type="SFColor" accessType="inputOutput" value="1 1 1"/>
</ProtoInterface><ProtoBody>
  <Transform><IS><connect nodeField="translation" protoField="x"/></IS>
    <ProtoInstance name="ColoredBox">
      <fieldValue name="size" value="1 1 1"/>
      <IS><connect nodeField="color" protoField="tint"/></IS>
    </ProtoInstance>
  </Transform>
</ProtoBody></ProtoDeclare>"""
    image = render(x3d(protos + CAMERA + """
<ProtoInstance name="Placed"><fieldValue name="x" value="-2 0 0"/>
  <fieldValue name="tint" value="1 0 0"/></ProtoInstance>
<ProtoInstance name="Placed"><fieldValue name="x" value="2 0 0"/>
  <fieldValue name="tint" value="0 1 1"/></ProtoInstance>"""))
    reference = render(x3d(CAMERA + plain_box(1, "1 0 0", -2) + plain_box(1, "0 1 1", 2)))
    assert_array_equal(image, reference)
    assert_array_equal(image[pixel(2, 0, 0.5)], [0, 1, 1])


def test_node_fields_default_and_field_value():
    protos = """
<ProtoDeclare name="Holder"><ProtoInterface>
  <field name="geom" type="SFNode" accessType="initializeOnly"><Sphere radius="0.5"/></field>
  <field name="kids" type="MFNode" accessType="inputOutput"/>
</ProtoInterface><ProtoBody>
  <Transform><IS><connect nodeField="children" protoField="kids"/></IS></Transform>
  <Shape><IS><connect nodeField="geometry" protoField="geom"/></IS></Shape>
</ProtoBody></ProtoDeclare>"""
    graph = load_string(x3d(protos + """
<Shape DEF="outer"><Box/></Shape>
<ProtoInstance name="Holder"><fieldValue name="kids"><Group/><Shape USE="outer"/></fieldValue>
</ProtoInstance>"""))
    transform = graph.roots[1]
    assert transform.type_name == "Transform"
    assert [n.type_name for n in transform["children"]] == ["Group", "Shape"]
    assert transform["children"][1] is graph.roots[0]          # USE of an outer DEF


def test_extern_proto_from_a_local_file():
    image = x3dtrace.load(SCENES / "coverage" / "proto_extern.x3d").render(W, H)
    assert_array_equal(image[pixel(-2, 0, 0.5)], [0, 1, 0])
    assert_array_equal(image[pixel(-2 - 0.6, 0, 0.5)], [0, 0, 0])
    assert_array_equal(image[pixel(2, 0, 1)], [0, 0, 1])
    assert_array_equal(image[pixel(2 - 0.9, -0.9, 1)], [0, 0, 1])


def test_extern_proto_outside_the_folder_is_not_read(tmp_path):
    """Not read, and (as browsers do) its instances are skipped with a warning."""
    inner = tmp_path / "scene"
    inner.mkdir()
    (tmp_path / "lib.x3d").write_text((SCENES / "coverage" / "proto_lib.x3d").read_text())
    text = x3d('<ExternProtoDeclare name="G" url=\'"../lib.x3d#GlowBox"\'/>'
               '<ProtoInstance name="G"/>')
    with pytest.warns(x3dtrace.X3DWarning) as caught:
        graph = load_string(text, base_dir=inner)
    messages = [str(w.message) for w in caught]
    assert any("reaches outside" in m for m in messages)
    assert any("no prototype file found" in m and "instances of 'G' are ignored" in m
               for m in messages)
    assert any("ProtoInstance 'G' ignored" in m for m in messages)
    assert graph.roots == ()


def test_def_names_are_scoped_per_body():
    protos = """
<ProtoDeclare name="Spinner"><ProtoInterface/><ProtoBody>
  <Transform DEF="T"><Shape><Box/></Shape></Transform>
  <TimeSensor DEF="clock" cycleInterval="4" loop="true"/>
  <PositionInterpolator DEF="move" key="0 1" keyValue="0 0 0 1 0 0"/>
  <ROUTE fromNode="clock" fromField="fraction_changed" toNode="move" toField="set_fraction"/>
  <ROUTE fromNode="move" fromField="value_changed" toNode="T" toField="translation"/>
</ProtoBody></ProtoDeclare>"""
    graph = load_string(x3d(protos + """
<Transform DEF="T" translation="5 0 0"/>
<ProtoInstance name="Spinner" DEF="one"/>
<ProtoInstance name="Spinner"/>
<TimeSensor DEF="clock" cycleInterval="1"/>"""))
    outer, one, two, clock = graph.roots
    assert graph.node("T") is outer and graph.node("one") is one
    assert graph.node("clock") is clock
    assert one.type_name == two.type_name == "Transform" and one is not two
    assert one.def_name == "one"
    # Each instance has its own pair of body routes, ending at its own Transform.
    ends = [r.to_node for r in graph.routes if r.to_field == "translation"]
    assert len(graph.routes) == 4 and set(map(id, ends)) == {id(one), id(two)}


def test_use_of_a_proto_instance():
    graph = load_string(x3d(COLORED_BOX + """
<Transform><ProtoInstance DEF="b" name="ColoredBox"/></Transform>
<Transform><ProtoInstance USE="b"/></Transform>"""))
    assert graph.roots[0]["children"][0] is graph.roots[1]["children"][0]


def test_route_to_an_interface_field_reaches_the_connected_field():
    animation = """<TimeSensor DEF="clock" cycleInterval="4" loop="true"/>
<ColorInterpolator DEF="fade" key="0 1" keyValue="1 0 0 0 0 1"/>
<ROUTE fromNode="clock" fromField="fraction_changed" toNode="fade" toField="set_fraction"/>"""
    graph = load_string(x3d(COLORED_BOX + CAMERA + '<ProtoInstance DEF="box" name="ColoredBox"/>'
                            + animation + '<ROUTE fromNode="fade" fromField="value_changed" '
                            'toNode="box" toField="set_color"/>'))
    route = graph.routes[-1]
    assert route.to_node.type_name == "Material" and route.to_field == "emissiveColor"
    image = x3dtrace.Scene(graph).render(W, H, time=1.0)
    reference = render(x3d(CAMERA + '<Shape><Box/><Appearance><Material DEF="m" '
                           'diffuseColor="0 0 0"/></Appearance></Shape>' + animation +
                           '<ROUTE fromNode="fade" fromField="value_changed" toNode="m" '
                           'toField="emissiveColor"/>'), time=1.0)
    assert_array_equal(image, reference)
    assert not np.array_equal(image[H // 2, W // 2], [0.8, 0.8, 0.8])


def error(text, match):
    with pytest.raises(x3dtrace.X3DError, match=match) as info:
        load_string(text, path="t.x3d")
    return info.value


def test_unknown_proto_name_names_the_line():
    exc = error(x3d(COLORED_BOX + '\n\n<ProtoInstance name="Nope"/>'), "unknown prototype 'Nope'")
    assert exc.loc.line == COLORED_BOX.count("\n") + 3 and str(exc).startswith(f"{exc.loc.path}:")


def test_unknown_field_value_names_the_line():
    exc = error(x3d(COLORED_BOX + '<ProtoInstance name="ColoredBox">\n'
                    '<fieldValue name="colour" value="1 0 0"/></ProtoInstance>'),
                "has no field 'colour'")
    assert exc.loc.line == COLORED_BOX.count("\n") + 2


def test_is_with_incompatible_types_names_the_line():
    bad = COLORED_BOX.replace('nodeField="size" protoField="size"',
                              'nodeField="size" protoField="color"')
    exc = error(x3d(bad + '<ProtoInstance name="ColoredBox"/>'), "types differ")
    assert exc.loc.line == 9          # the <connect> element


def test_is_with_incompatible_access_is_refused():
    bad = COLORED_BOX.replace('accessType="initializeOnly" value="2 2 2"',
                              'accessType="inputOutput" value="2 2 2"')
    error(x3d(bad + '<ProtoInstance name="ColoredBox"/>'), "initializeOnly Box.size")


def test_a_proto_that_instantiates_itself_is_an_error():
    loop = ('<ProtoDeclare name="L"><ProtoBody><Group><ProtoInstance name="L"/></Group>'
            '</ProtoBody></ProtoDeclare><ProtoInstance name="L"/>')
    error(x3d(loop), "instantiates itself")


def test_bad_default_value_names_the_field():
    bad = COLORED_BOX.replace('value="2 2 2"', 'value="2 2"')
    error(x3d(bad), "ColoredBox.*size")


def test_deeply_nested_instances_are_a_clear_error():
    decls = '<ProtoDeclare name="P0"><ProtoBody><Group/></ProtoBody></ProtoDeclare>'
    for i in range(1, 300):
        decls += (f'<ProtoDeclare name="P{i}"><ProtoBody><ProtoInstance name="P{i - 1}"/>'
                  "</ProtoBody></ProtoDeclare>")
    error(x3d(decls + '<ProtoInstance name="P299"/>'), "nest deeper than")


def test_exponential_expansion_is_bounded(monkeypatch):
    from x3dtrace.loader import proto
    monkeypatch.setattr(proto, "MAX_EXPANDED", 5000)
    decls = '<ProtoDeclare name="P0"><ProtoBody><Group/></ProtoBody></ProtoDeclare>'
    for i in range(1, 20):
        decls += (f'<ProtoDeclare name="P{i}"><ProtoBody><Group>'
                  + f'<ProtoInstance name="P{i - 1}"/>' * 4 + "</Group></ProtoBody></ProtoDeclare>")
    error(x3d(decls + '<ProtoInstance name="P19"/>'), "expansion exceeds 5000 elements")


def test_fields_declared_without_a_value_are_zero():
    graph = load_string(x3d("""<ProtoDeclare name="Z"><ProtoInterface>
  <field name="n" type="SFInt32" accessType="initializeOnly"/>
  <field name="r" type="SFFloat" accessType="initializeOnly"/>
  <field name="p" type="SFVec3f" accessType="initializeOnly"/>
</ProtoInterface><ProtoBody><Switch><IS><connect nodeField="whichChoice" protoField="n"/>
</IS></Switch><Sphere><IS><connect nodeField="radius" protoField="r"/></IS></Sphere>
</ProtoBody></ProtoDeclare><ProtoInstance name="Z"/>"""))
    assert graph.roots[0]["whichChoice"] == 0


def test_coverage_scene_animates_each_instance():
    scene = x3dtrace.load(SCENES / "coverage" / "proto_spinner.x3d")
    left = scene.graph.node("left")
    assert left.type_name == "Transform"
    assert scene.graph.node("clock")["cycleInterval"] == 2          # the outer clock
    to_rotation = [r for r in scene.graph.routes if r.to_field == "rotation"]
    assert len(to_rotation) == 2 and to_rotation[0].to_node is left
    a, b = scene.render(64, 48, time=0.0), scene.render(64, 48, time=0.5)
    assert not np.array_equal(a[:, :32], b[:, :32])                  # the box turned by π/4
