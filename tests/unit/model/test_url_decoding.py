"""Percent-encoded URLs (RFC 3986 2.1) are decoded before the folder rules see them."""

import warnings

import pytest

import x3dtrace
from tests.conftest import x3d
from x3dtrace import X3DWarning


def test_a_percent_encoded_inline_url_finds_the_file(tmp_path):
    (tmp_path / "sub dir").mkdir()
    (tmp_path / "sub dir" / "a b.x3d").write_text(x3d('<Shape DEF="inner"><Box/></Shape>'))
    path = tmp_path / "main.x3d"
    path.write_text(x3d('<Inline url="&quot;sub%20dir/a%20b.x3d&quot;"/>'))
    with warnings.catch_warnings():
        warnings.simplefilter("error", X3DWarning)
        scene = x3dtrace.load(path)
    inline = scene.graph.roots[0]
    assert [n.type_name for n in inline.values["children"]] == ["Shape"]
    assert (tmp_path / "sub dir" / "a b.x3d").resolve() in scene.files()


def test_utf8_escapes_decode_to_the_character(tmp_path):
    (tmp_path / "café.x3d").write_text(x3d("<Shape><Box/></Shape>"))
    path = tmp_path / "main.x3d"
    path.write_text(x3d('<Inline url="caf%C3%A9.x3d"/>'))
    scene = x3dtrace.load(path)
    assert len(scene.graph.roots[0].values["children"]) == 1


@pytest.mark.parametrize("url", ["%2e%2e/outside.x3d", "%2E%2E%2Foutside.x3d",
                                 ".%2e/outside.x3d"])
def test_encoded_dot_dot_does_not_escape_the_folder(tmp_path, url):
    (tmp_path / "outside.x3d").write_text(x3d("<Shape><Box/></Shape>"))
    path = tmp_path / "scene" / "main.x3d"
    path.parent.mkdir()
    path.write_text(x3d(f'<Inline url="{url}"/>'))
    with pytest.warns(X3DWarning, match="reaches outside the scene's folder"):
        scene = x3dtrace.load(path)
    assert scene.graph.roots[0].values["children"] == ()
    assert (tmp_path / "outside.x3d").resolve() not in scene.files()


@pytest.mark.parametrize("url, why", [
    ("a%00b.x3d", "NUL"),
    ("a%zzb.x3d", "malformed percent escape '%zz'"),
    ("a%4.x3d", "malformed percent escape '%4.'"),
    ("trailing%", "malformed percent escape '%'"),
    ("a%ff.x3d", "not UTF-8"),
])
def test_bad_escapes_are_a_warning_naming_the_url(tmp_path, url, why):
    path = tmp_path / "main.x3d"
    path.write_text(x3d(f'\n<Inline url="{url}"/>'))
    with pytest.warns(X3DWarning) as record:
        x3dtrace.load(path)
    messages = [str(w.message) for w in record]
    assert any(f"main.x3d:2: Inline.url: URL {url!r} cannot be read" in m and why in m
               for m in messages), messages


def test_decode_path_rules():
    from x3dtrace.model.urls import URLError, decode_path

    assert decode_path("a%20b/c%2Fd") == "a b/c/d"
    assert decode_path("plain/name.png") == "plain/name.png"
    assert decode_path("%25") == "%"
    with pytest.raises(URLError):
        decode_path("%G0")


def test_encoded_texture_url_is_a_scene_file(tmp_path):
    from PIL import Image

    Image.new("RGB", (2, 2), (255, 0, 0)).save(tmp_path / "my tex.png")
    path = tmp_path / "main.x3d"
    path.write_text(x3d('<Shape><Appearance><ImageTexture url="my%20tex.png"/></Appearance>'
                        "<Box/></Shape>"))
    scene = x3dtrace.load(path)
    assert (tmp_path / "my tex.png").resolve() in scene.files()
    assert scene.file_reads()[-1].copy_problem() is None
