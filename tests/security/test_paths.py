"""Inline and texture URLs reach only files under the scene's folder (or --allow-outside).

Layout of each test (tmp_path):

    outside/secret.x3d   a valid scene with a DEF'd node, outside the scene folder
    outside/secret.png   a texture outside the scene folder
    scene/               the folder of the scene under test

Refused URLs give an X3DWarning naming them and load nothing; the check is the
loaded graph (no node from the outside file) and the warning text.  Inline
cycles are X3DErrors naming the cycle, found before any deep recursion.
"""

from __future__ import annotations

import time
import warnings

import numpy as np
import pytest
from PIL import Image

import x3dtrace
from tests.conftest import x3d
from x3dtrace import X3DError, X3DWarning
from x3dtrace.cli import main

OUTSIDE_SCENE = x3d('<Shape DEF="FROM_OUTSIDE"><Box/></Shape>')


@pytest.fixture
def layout(tmp_path):
    outside = tmp_path / "outside"
    scene = tmp_path / "scene"
    outside.mkdir()
    scene.mkdir()
    (outside / "secret.x3d").write_text(OUTSIDE_SCENE)
    Image.new("RGB", (2, 2), (255, 0, 0)).save(outside / "secret.png")
    return tmp_path


def inline_scene(folder, url) -> "x3dtrace.Scene":
    path = folder / "main.x3d"
    path.write_text(x3d(f"<Inline url='\"{url}\"'/>"))
    return path


def loaded_names(scene) -> set:
    names = set()
    stack = list(scene.graph.roots)
    while stack:
        node = stack.pop()
        if node.def_name:
            names.add(node.def_name)
        stack.extend(node.children_nodes())
    return names


def refused_urls(layout):
    outside = layout / "outside"
    return {
        "parent folder": "../outside/secret.x3d",
        "absolute path": str(outside / "secret.x3d"),
        "file URL": f"file://{outside / 'secret.x3d'}",
        "file: URL": f"file:{outside / 'secret.x3d'}",
        "system file": "file:///etc/passwd",
        "dot-dot inside": "sub/../../outside/secret.x3d",
    }


@pytest.mark.parametrize("kind", ["parent folder", "absolute path", "file URL", "file: URL",
                                  "system file", "dot-dot inside"])
def test_inline_outside_the_scene_folder_is_refused(layout, kind):
    url = refused_urls(layout)[kind]
    path = inline_scene(layout / "scene", url)
    with pytest.warns(X3DWarning, match=r"reaches outside the scene's folder; not read"):
        scene = x3dtrace.load(path)
    assert "FROM_OUTSIDE" not in loaded_names(scene)


def test_symlink_pointing_outside_is_refused(layout):
    (layout / "scene" / "link.x3d").symlink_to(layout / "outside" / "secret.x3d")
    path = inline_scene(layout / "scene", "link.x3d")
    with pytest.warns(X3DWarning, match=r"'link\.x3d' reaches outside"):
        scene = x3dtrace.load(path)
    assert "FROM_OUTSIDE" not in loaded_names(scene)


def test_symlinked_folder_pointing_outside_is_refused(layout):
    (layout / "scene" / "dir").symlink_to(layout / "outside", target_is_directory=True)
    path = inline_scene(layout / "scene", "dir/secret.x3d")
    with pytest.warns(X3DWarning, match=r"reaches outside"):
        scene = x3dtrace.load(path)
    assert "FROM_OUTSIDE" not in loaded_names(scene)


def test_symlink_inside_the_folder_is_followed(layout):
    (layout / "scene" / "real.x3d").write_text(OUTSIDE_SCENE)
    (layout / "scene" / "link.x3d").symlink_to(layout / "scene" / "real.x3d")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        scene = x3dtrace.load(inline_scene(layout / "scene", "link.x3d"))
    assert "FROM_OUTSIDE" in loaded_names(scene)


def test_allow_outside_lets_inline_read_that_folder(layout):
    path = inline_scene(layout / "scene", "../outside/secret.x3d")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        scene = x3dtrace.load(path, allow_outside=[layout / "outside"])
    assert "FROM_OUTSIDE" in loaded_names(scene)


def test_allow_outside_is_exactly_that_folder(layout):
    """Allowing outside/ does not allow its parent (tmp_path)."""
    (layout / "other.x3d").write_text(OUTSIDE_SCENE)
    path = inline_scene(layout / "scene", "../other.x3d")
    with pytest.warns(X3DWarning, match=r"reaches outside"):
        scene = x3dtrace.load(path, allow_outside=[layout / "outside"])
    assert "FROM_OUTSIDE" not in loaded_names(scene)


def test_cli_allow_outside(layout, capsys):
    path = inline_scene(layout / "scene", "../outside/secret.x3d")
    out = layout / "out.png"
    assert main(["render", str(path), "-o", str(out), "--size", "8x8", "--spp", "1"]) == 0
    assert "reaches outside" in capsys.readouterr().err
    assert main(["render", str(path), "-o", str(out), "--size", "8x8", "--spp", "1",
                 "--allow-outside", str(layout / "outside")]) == 0
    assert "reaches outside" not in capsys.readouterr().err


# -- textures --------------------------------------------------------------------------------

def texture_scene(folder, url):
    path = folder / "tex.x3d"
    path.write_text(x3d('<Viewpoint position="0 0 3"/><Shape><Appearance><Material/>'
                        f"<ImageTexture url='\"{url}\"'/></Appearance><Box/></Shape>"))
    return path


@pytest.mark.parametrize("url", ["../outside/secret.png", "{outside}/secret.png",
                                 "file://{outside}/secret.png"])
def test_texture_outside_the_scene_folder_is_refused(layout, url):
    url = url.format(outside=layout / "outside")
    scene = x3dtrace.load(texture_scene(layout / "scene", url))
    with pytest.warns(X3DWarning, match=r"reaches outside the scene's folder"):
        scene.render(8, 8)


def test_texture_symlink_pointing_outside_is_refused(layout):
    (layout / "scene" / "t.png").symlink_to(layout / "outside" / "secret.png")
    scene = x3dtrace.load(texture_scene(layout / "scene", "t.png"))
    with pytest.warns(X3DWarning, match=r"'t\.png' reaches outside"):
        scene.render(8, 8)


def test_texture_allow_outside(layout):
    scene = x3dtrace.load(texture_scene(layout / "scene", "../outside/secret.png"),
                          allow_outside=[layout / "outside"])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        image = scene.render(9, 9)
    centre = image[4, 4]
    assert centre[0] > 0 and centre[1] == 0 and centre[2] == 0   # the red texture, lit


# -- odd URLs ------------------------------------------------------------------------------

def test_overlong_inline_url_is_a_warning_not_oserror(tmp_path):
    """ENAMETOOLONG from the OS becomes 'not found', like any other missing file."""
    path = inline_scene(tmp_path, "a" * 300)
    with pytest.warns(X3DWarning, match=r"no Inline file found"):
        x3dtrace.load(path)


def test_overlong_texture_url_is_a_warning_not_oserror(tmp_path):
    scene = x3dtrace.load(texture_scene(tmp_path, "a" * 300))
    with warnings.catch_warnings(record=True) as caught:   # (pytest.warns would mask
        warnings.simplefilter("always")                     # the OSError)
        scene.render(8, 8)
    assert any("texture not found" in str(w.message) for w in caught)


def test_symlink_loop_is_a_warning(tmp_path):
    (tmp_path / "loop.x3d").symlink_to(tmp_path / "loop.x3d")
    path = inline_scene(tmp_path, "loop.x3d")
    with pytest.warns(X3DWarning):
        x3dtrace.load(path)


# -- cycles ---------------------------------------------------------------------------------

def test_self_including_inline_is_an_error_naming_the_cycle(tmp_path):
    path = tmp_path / "a.x3d"
    path.write_text(x3d("<Inline url='\"a.x3d\"'/>"))
    t = time.perf_counter()
    with pytest.raises(X3DError, match=r"a\.x3d:1: Inline\.url: Inline includes itself "
                                       r"through a\.x3d \(a cycle\)"):
        x3dtrace.load(path)
    assert time.perf_counter() - t < 1.0


def test_two_file_cycle_is_an_error_naming_the_cycle(tmp_path):
    (tmp_path / "a.x3d").write_text(x3d("<Inline url='\"b.x3d\"'/>"))
    (tmp_path / "b.x3d").write_text(x3d("<Inline url='\"./sub/../a.x3d\"'/>"))
    (tmp_path / "sub").mkdir()
    t = time.perf_counter()
    with pytest.raises(X3DError, match=r"b\.x3d:1: Inline\.url: Inline includes itself "
                                       r"through a\.x3d \(a cycle\)"):
        x3dtrace.load(tmp_path / "a.x3d")
    assert time.perf_counter() - t < 1.0


def test_cycle_through_a_symlink_is_found(tmp_path):
    (tmp_path / "a.x3d").write_text(x3d("<Inline url='\"alias.x3d\"'/>"))
    (tmp_path / "alias.x3d").symlink_to(tmp_path / "a.x3d")
    with pytest.raises(X3DError, match=r"a cycle"):
        x3dtrace.load(tmp_path / "a.x3d")


def test_same_file_inlined_twice_side_by_side_is_not_a_cycle(tmp_path):
    (tmp_path / "box.x3d").write_text(x3d("<Shape><Box/></Shape>"))
    (tmp_path / "main.x3d").write_text(x3d("<Inline url='\"box.x3d\"'/>"
                                           "<Inline url='\"box.x3d\"'/>"))
    scene = x3dtrace.load(tmp_path / "main.x3d")
    assert np.all(np.isfinite(scene.render(8, 8)))
