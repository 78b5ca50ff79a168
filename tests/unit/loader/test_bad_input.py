"""Bad input: each gives an X3DError or X3DWarning naming file:line, node and field."""

import re

import pytest

import x3dtrace
from tests.conftest import x3d
from x3dtrace import X3DError, X3DWarning


def load(text, tmp_path, name="scene.x3d"):
    path = tmp_path / name
    path.write_text(text)
    return x3dtrace.load(path)


def test_malformed_xml_names_file_and_line(tmp_path):
    with pytest.raises(X3DError, match=r"scene\.x3d:3: malformed XML"):
        load('<X3D>\n<Scene>\n<Shape></Scene></X3D>', tmp_path)


def test_unknown_node_warns_and_is_ignored(tmp_path):
    text = x3d('\n<Shape><Box/></Shape>\n<Frobnicator size="1"/>')
    with pytest.warns(X3DWarning, match=r"scene\.x3d:3: Frobnicator: unknown node"):
        scene = load(text, tmp_path)
    assert [n.type_name for n in scene.graph.roots] == ["Shape"]


def test_unknown_field_warns(tmp_path):
    with pytest.warns(X3DWarning, match=r"scene\.x3d:2: Box\.colour: unknown field"):
        load(x3d('\n<Shape><Box colour="1 0 0"/></Shape>'), tmp_path)


@pytest.mark.parametrize("node, field, value, what", [
    ("Box", "size", "1 2", r"expected 3 number\(s\)"),
    ("Sphere", "radius", "abc", r"'abc' is not a number"),
    ("Cylinder", "top", "maybe", r"is not TRUE or FALSE"),
    ("Sphere", "radius", "nan", r"NaN or infinite"),
])
def test_wrong_field_value_is_an_error(tmp_path, node, field, value, what):
    text = x3d(f'\n\n<Shape DEF="s"><{node} {field}="{value}"/></Shape>')
    with pytest.raises(X3DError, match=rf"scene\.x3d:3: {node}\.{field}: bad .*{what}"):
        load(text, tmp_path)


def test_non_positive_radius_is_an_error_at_render(tmp_path):
    scene = load(x3d('\n<Shape><Sphere radius="-1"/></Shape>'), tmp_path)
    with pytest.raises(X3DError, match=r"scene\.x3d:2: Sphere\.radius: must be > 0"):
        scene.render(8, 8)


def test_index_out_of_range(tmp_path):
    text = x3d('\n<Shape>\n<IndexedFaceSet coordIndex="0 1 7 -1">'
               '<Coordinate point="0 0 0 1 0 0 0 1 0"/></IndexedFaceSet></Shape>')
    scene = load(text, tmp_path)
    with pytest.raises(X3DError, match=r"scene\.x3d:3: IndexedFaceSet\.coordIndex: .*7"):
        scene.render(8, 8)


def test_missing_inline_file_warns(tmp_path):
    text = x3d('\n<Inline url=\'"nothere.x3d" "alsonot.x3d"\'/>')
    with pytest.warns(X3DWarning, match=r"scene\.x3d:2: Inline\.url: no Inline file found "
                                        r"\(tried 'nothere\.x3d', 'alsonot\.x3d'\)"):
        load(text, tmp_path)


def test_inline_alternatives_tried_in_order(tmp_path):
    (tmp_path / "part.x3d").write_text(x3d('<Shape><Box/></Shape>'))
    scene = load(x3d('<Inline DEF="i" url=\'"missing.x3d" "part.x3d"\'/>'), tmp_path)
    inline = scene.graph.roots[0]
    assert [n.type_name for n in inline["children"]] == ["Shape"]
    assert scene.render(20, 20).max() > 0


def test_use_of_undefined_def(tmp_path):
    with pytest.raises(X3DError, match=r"scene\.x3d:2: Shape\.USE: USE 'nope' names no DEF"):
        load(x3d('\n<Shape USE="nope"/>'), tmp_path)


def test_cli_one_line_error(tmp_path, capsys):
    from x3dtrace.cli import main
    path = tmp_path / "bad.x3d"
    path.write_text(x3d('<Shape><Box size="1 2"/></Shape>'))
    code = main(["render", str(path), "-o", str(tmp_path / "out.png")])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2
    assert len(err) == 1 and re.match(r"error: .*bad\.x3d:1: Box\.size: bad SFVec3f", err[0])
    assert not (tmp_path / "out.png").exists()
