"""The Classic VRML encodings (.x3dv, ISO/IEC 19776-2; VRML97 .wrl) load into the
same node model as the XML encoding: same nodes, defaults, errors, and the
Classic file's line numbers.

Reference: scenes/cube.x3dv and scenes/cube.wrl are scenes/cube.x3d (the course
seed's cube, front-face centre (168, 168, 15)) written by hand in each encoding;
their 8-bit images must be byte-identical to the XML one's.
"""

import warnings

import numpy as np
import pytest
from numpy.testing import assert_array_equal

import x3dtrace
from tests.conftest import SCENES, x3d
from x3dtrace.loader.xml import load_string
from x3dtrace.model.nodes import Node


def image8(path, w=151, h=101):
    return x3dtrace.to_8bit(x3dtrace.load(path).render(w, h))


@pytest.mark.parametrize("suffix", ["x3dv", "wrl"])
def test_seed_cube_renders_byte_identically(suffix):
    reference = image8(SCENES / "cube.x3d")
    image = image8(SCENES / f"cube.{suffix}")
    assert image.tobytes() == reference.tobytes()
    assert tuple(image[50, 75]) == (168, 168, 15)


def classic(body, header="#X3D V3.3 utf8", path="t.x3dv"):
    return load_string(f"{header}\n{body}", path=path)


def test_versions_from_the_header():
    assert classic("Group {}").version == (3, 3)
    assert classic("Group {}", "#X3D V4.0 utf8").version == (4, 0)
    graph = classic("SpotLight {}", "#VRML V2.0 utf8", "t.wrl")
    assert graph.version == (3, 0)
    assert graph.roots[0]["cutOffAngle"] == pytest.approx(np.pi / 4)    # the 3.x default


def test_same_node_model_as_xml():
    text = """
    DEF T Transform {   # a comment { with braces [
      translation 1 2 3
      rotation 0 1 0 1.5
      children [
        DEF S Shape {
          geometry IndexedFaceSet {
            coord Coordinate { point [ 0 0 0, 1 0 0, 1 1 0 ] }
            coordIndex [ 0 1 2 -1 ]   # trailing comment
            solid FALSE
          }
          appearance NULL
        }
        Shape { geometry Text { string [ "say \\"hi\\"" "back\\\\slash" "#not a comment" ] } }
        USE S
      ]
    }
    WorldInfo { title "A \\"quoted\\" title" info "one" }
    TimeSensor { cycleInterval 2 loop TRUE }
    """
    graph = classic(text)
    xml = load_string(x3d(
        '<Transform DEF="T" translation="1 2 3" rotation="0 1 0 1.5">'
        '<Shape DEF="S"><IndexedFaceSet coordIndex="0 1 2 -1" solid="false">'
        '<Coordinate point="0 0 0, 1 0 0, 1 1 0"/></IndexedFaceSet></Shape>'
        '<Shape><Text string=\'"say \\"hi\\"" "back\\\\slash" "#not a comment"\'/></Shape>'
        '<Shape USE="S"/></Transform>'
        '<WorldInfo title=\'A "quoted" title\' info=\'"one"\'/>'
        '<TimeSensor cycleInterval="2" loop="true"/>'))
    assert len(graph.roots) == len(xml.roots) == 3
    for a, b in zip(graph.walk(), xml.walk(), strict=True):
        assert a.type_name == b.type_name and a.def_name == b.def_name
        for name, value in b.values.items():
            if isinstance(value, Node) or (isinstance(value, tuple) and value
                                           and isinstance(value[0], Node)):
                continue                                   # compared by the walk
            if isinstance(value, np.ndarray):
                assert_array_equal(a.values[name], value)
            else:
                assert a.values[name] == value, name
    transform = graph.roots[0]
    assert transform["children"][0] is transform["children"][2]      # DEF/USE
    assert transform["children"][1]["geometry"]["string"] == (
        'say "hi"', "back\\slash", "#not a comment")
    assert graph.roots[1]["title"] == 'A "quoted" title'
    assert transform.loc.line == 3 and transform["children"][0].loc.line == 7


def test_route_statements():
    graph = classic("""
    DEF clock TimeSensor { cycleInterval 4 loop TRUE }
    DEF move PositionInterpolator { key [0 1] keyValue [0 0 0, 1 0 0] }
    DEF T Transform { children Shape { geometry Box {} } }
    ROUTE clock.fraction_changed TO move.set_fraction
    ROUTE move.value_changed TO T.set_translation
    """)
    assert [(r.from_field, r.to_field) for r in graph.routes] == [
        ("fraction_changed", "set_fraction"), ("value_changed", "translation")]
    assert graph.routes[1].loc.line == 7


def test_proto_in_classic_matches_xml():
    wrl = """
    PROTO ColoredBox [ field SFVec3f size 2 2 2  exposedField SFColor color 0.8 0.8 0.8 ] {
      Shape {
        geometry Box { size IS size }
        appearance Appearance { material Material { diffuseColor 0 0 0 emissiveColor IS color } }
      }
    }
    Viewpoint { position 0 0 10 }
    NavigationInfo { headlight FALSE }
    Transform { translation -2 0 0 children ColoredBox { size 1 1 1 color 1 0 0 } }
    Transform { translation 2 0 0 children ColoredBox { color 0 0 1 } }
    """
    scene = x3dtrace.Scene(classic(wrl, "#VRML V2.0 utf8", "t.wrl"))
    from tests.features.test_proto import TWO_BOXES
    assert_array_equal(scene.render(101, 101), x3dtrace.loads(TWO_BOXES).render(101, 101))


def test_externproto_and_inline_of_classic_files(tmp_path):
    (tmp_path / "lib.x3dv").write_text("""#X3D V3.3 utf8
PROTO Glow [ inputOutput SFColor c 1 0 0 ] {
  Shape { geometry Sphere {} appearance Appearance { material Material { emissiveColor IS c } } }
}
""")
    (tmp_path / "main.x3dv").write_text("""#X3D V3.3 utf8
EXTERNPROTO Glow [ inputOutput SFColor c ] [ "lib.x3dv#Glow" ]
Glow { c 0 1 0 }
Inline { url "part.wrl" }
""")
    (tmp_path / "part.wrl").write_text("#VRML V2.0 utf8\nShape { geometry Box {} }\n")
    graph = x3dtrace.load(tmp_path / "main.x3dv").graph
    shape, inline = graph.roots
    assert tuple(shape["appearance"]["material"]["emissiveColor"]) == (0, 1, 0)
    assert inline["children"][0]["geometry"].type_name == "Box"


def error(text, match, header="#X3D V3.3 utf8"):
    with pytest.raises(x3dtrace.X3DError, match=match) as info:
        classic(text, header)
    assert str(info.value).startswith(f"{info.value.loc.path}:{info.value.loc.line}")
    return info.value


def test_syntax_error_names_file_and_line():
    exc = error("Group {\n  children [\n    Shape { geometry Box { size 1 1 1 }\n  ]\n}",
                "expected a field name")
    assert exc.loc.line == 5 and exc.loc.path.endswith("t.x3dv")


@pytest.mark.parametrize("body, match, line", [
    ("Group {\n children [ Shape {} \n", "close the list opened at line 3", 3),
    ("Group {\n children [ Shape {} ]\n", "missing '}' for Group opened at line 2", 3),
    ('WorldInfo {\n title "open', "string is not closed", 2),
    ("Transform {\n translation 1 2 3\n rotation }", "has no value", 3),
    ("\n\nROUTE a.b FROM c.d", "expected TO", 3),
    ("Shape {\n geometry USE nothing }", "USE 'nothing' names no DEF", 2),
    ("\n12 Group {}", "expected a node", 2),
    ("PROTO P [ field SFWhat x 1 ] { Group {} }", "unknown field type", 1),
])
def test_syntax_errors(body, match, line):
    assert error(body, match).loc.line == line + 1          # the header is line 1


def test_field_errors_have_the_same_messages_as_xml():
    exc = error("\nTransform {\n translation 1 2 }", "expected 3 number")
    assert exc.loc.line == 3 and exc.field == "translation"
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        classic("\nBox { colour 1 0 0 }")
    assert any("t.x3dv:3: Box.colour: unknown field" in str(w.message) for w in caught)


def test_missing_header():
    with pytest.raises(x3dtrace.X3DError, match=r"t\.wrl:1: .*no Classic VRML header"):
        load_string("Group {}", path="t.wrl")
    with pytest.raises(x3dtrace.X3DError, match="no Classic VRML header"):
        load_string("#VRML V1.0 ascii\nSeparator {}")


def test_deep_nesting_is_a_clear_error():
    depth = 5000
    text = "Group { children " * depth + "Group {}" + " }" * depth
    with pytest.raises(x3dtrace.X3DError, match="nest deeper than 256"):
        classic(text)


def test_large_number_lists_are_read():
    n = 200_000
    graph = classic("Shape { geometry IndexedFaceSet { coordIndex [ "
                    + " ".join(["0 1 2 -1"] * n) + " ]\n coord Coordinate { point [0 0 0 "
                    "1 0 0 0 1 0] } } }")
    assert graph.roots[0]["geometry"]["coordIndex"].shape == (4 * n,)


def test_vrml97_field_names_renamed_in_x3d():
    graph = classic("""
    Switch { whichChoice 1 choice [ Group {} Shape {} ] }
    LOD { range [ 10 ] level [ Shape {} Group {} ] }
    Collision { collide FALSE }
    """, "#VRML V2.0 utf8", "t.wrl")
    switch, lod, collision = graph.roots
    assert [n.type_name for n in switch["children"]] == ["Group", "Shape"]
    assert [n.type_name for n in lod["children"]] == ["Shape", "Group"]
    assert collision["enabled"] is False


def test_comments_inside_number_lists():
    graph = classic("Shape { geometry IndexedFaceSet { coordIndex [ 0 1 # ] not the end\n"
                    " 2 -1 ] coord Coordinate { point [ 0 0 0, 1 0 0, 1 1 0 ] } } }")
    assert list(graph.roots[0]["geometry"]["coordIndex"]) == [0, 1, 2, -1]


def test_mutated_files_load_or_fail_with_x3derror():
    """Seeded token-level mutations of a Classic file (ROUTE, PROTO, IS, Script,
    EXTERNPROTO): every outcome is a scene or an X3DError, never another exception."""
    import random
    source = (SCENES / "cube.x3dv").read_text() + """
    PROTO P [ field SFVec3f s 1 1 1 exposedField MFString t [ "a" "b\\\\"" ] ] {
      Transform { children Shape { geometry Box { size IS s } } } }
    DEF A P { s 2 2 2 }  DEF B Script { field SFBool b TRUE url "x" }
    DEF C TimeSensor { loop TRUE }  ROUTE C.isActive TO B.b
    EXTERNPROTO E [ field SFInt32 x ] "missing.x3dv#E"
    """
    tokens = source.replace("\n", " \n ").split(" ")
    extra = ['"', "[", "{", "}", "]", "NULL", "USE", "DEF", "IS", "\x01", '"a\\"', "PROTO",
             "1e999", "E { x 3 }", "USE A"]
    rng = random.Random(19776)
    for _ in range(400):
        t = list(tokens)
        for _ in range(rng.randint(1, 5)):
            k, op = rng.randrange(len(t)), rng.random()
            if op < 0.3:
                del t[k]
            elif op < 0.6:
                t.insert(k, rng.choice(t + extra))
            else:
                t[k] = rng.choice(t)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            try:
                load_string("#X3D V3.3 utf8\n" + " ".join(t), path="m.x3dv")
            except x3dtrace.X3DError:
                pass
