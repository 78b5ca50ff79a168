"""Outputs: only a regular file or a new name is ever replaced; errors name the path
as given (never the hidden temporary name); the scene's own files are refused."""

import os
import stat

import numpy as np
import pytest

import x3dtrace
from tests.conftest import x3d
from x3dtrace import X3DError
from x3dtrace.output import image as output

IMAGE = np.full((2, 3, 3), 0.5, np.float32)


def no_leftovers(folder):
    return [p.name for p in folder.iterdir() if p.name.endswith(".part")] == []


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="needs named pipes")
def test_a_fifo_is_not_replaced(tmp_path):
    fifo = tmp_path / "out.png"
    os.mkfifo(fifo)
    with pytest.raises(X3DError, match=rf"^cannot write {fifo}: it is a named pipe \(FIFO\); "
                                       "x3dtrace replaces only regular files"):
        output.save_png(IMAGE, fifo)
    assert stat.S_ISFIFO(os.lstat(fifo).st_mode)
    assert no_leftovers(tmp_path)


def test_a_character_device_is_not_replaced(tmp_path):
    device = tmp_path / "null"
    try:
        os.mknod(device, stat.S_IFCHR | 0o666, os.makedev(1, 3))     # a /dev/null of our own
    except (PermissionError, OSError, AttributeError):
        pytest.skip("cannot create a device node here")
    with pytest.raises(X3DError, match=rf"^cannot write {device}: it is a character device"):
        output.save_png(IMAGE, device)
    assert stat.S_ISCHR(os.lstat(device).st_mode)
    assert no_leftovers(tmp_path)


def test_dev_null_is_refused_documented():
    if not os.path.exists("/dev/null"):
        pytest.skip("no /dev/null")
    with pytest.raises(X3DError, match=r"^cannot write /dev/null: it is a character device"):
        output.check_output_path("/dev/null")


def test_a_folder_and_links_to_special_files_are_refused(tmp_path):
    folder = tmp_path / "pictures"
    folder.mkdir()
    with pytest.raises(X3DError, match=rf"^cannot write {folder}: it is a folder"):
        output.save_png(IMAGE, folder)
    link = tmp_path / "link.png"
    link.symlink_to(folder)
    with pytest.raises(X3DError, match=rf"^cannot write {link}: it is a symbolic link to a "
                                       "folder"):
        output.write_image(link, np.zeros((2, 2, 3), np.uint8))
    assert folder.is_dir() and link.is_symlink()
    if hasattr(os, "mkfifo"):
        os.mkfifo(tmp_path / "pipe")
        other = tmp_path / "pipe.gif"
        other.symlink_to(tmp_path / "pipe")
        with pytest.raises(X3DError, match=rf"^cannot write {other}: it is a symbolic link to "
                                           r"a named pipe"):
            output.write_animation(other, [np.zeros((2, 2, 3), np.uint8)] * 2, [100, 100])
    assert no_leftovers(tmp_path)


def test_regular_files_and_new_names_are_written(tmp_path):
    existing = tmp_path / "old.png"
    existing.write_bytes(b"old bytes")
    output.save_png(IMAGE, existing)
    output.save_png(IMAGE, tmp_path / "new" / "fresh.png")
    for path in (existing, tmp_path / "new" / "fresh.png"):
        assert path.read_bytes().startswith(b"\x89PNG")


def test_a_long_name_that_fits_is_written_and_an_over_long_one_is_named(tmp_path):
    fits = tmp_path / ("a" * 250 + ".png")              # 254 bytes: fits NAME_MAX (255)
    output.save_png(IMAGE, fits)
    assert fits.read_bytes().startswith(b"\x89PNG")
    too_long = tmp_path / ("b" * 300 + ".png")
    with pytest.raises(X3DError) as err:
        output.save_png(IMAGE, too_long)
    message = str(err.value)
    assert message.startswith(f"cannot write {too_long}: the file name is 304 bytes")
    assert ".part" not in message
    assert no_leftovers(tmp_path)


def test_the_scene_and_the_files_it_reads_are_protected(tmp_path, monkeypatch):
    from PIL import Image

    Image.new("RGB", (2, 2)).save(tmp_path / "wood.png")
    (tmp_path / "part.x3d").write_text(x3d("<Shape><Box/></Shape>"))
    scene_path = tmp_path / "scene.x3d"
    scene_path.write_text(x3d('<Inline url="part.x3d"/><Shape><Appearance><ImageTexture '
                              'url="wood.png"/></Appearance><Box/></Shape>'))
    scene = x3dtrace.load(scene_path)
    files = scene.files()
    for name in ("scene.x3d", "part.x3d", "wood.png"):
        with pytest.raises(X3DError, match=r"a file the scene reads"):
            output.check_output_path(tmp_path / name, files)
    elsewhere = tmp_path / "out"
    elsewhere.mkdir()
    (elsewhere / "scene-link.x3d").symlink_to(scene_path)
    with pytest.raises(X3DError, match=rf"^cannot write {elsewhere / 'scene-link.x3d'}: it is "):
        output.check_output_path(elsewhere / "scene-link.x3d", files)
    monkeypatch.chdir(tmp_path)                          # a relative spelling of the scene
    with pytest.raises(X3DError, match=r"^cannot write \./scene\.x3d: it is "):
        output.check_output_path("./scene.x3d", files)
    assert output.check_output_path(tmp_path / "render.png", files) == tmp_path / "render.png"
