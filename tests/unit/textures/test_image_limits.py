"""Images from strangers: sizes are checked from the header before anything is decoded."""

import struct
import time

import numpy as np
import pytest

import x3dtrace
from tests.conftest import png_header_only, x3d
from x3dtrace import X3DError, X3DWarning


def gif_canvas(width, height, frames=1):
    """A GIF whose logical screen is width × height, with 1×1 frames (tens of bytes)."""
    data = b"GIF89a" + struct.pack("<HH", width, height) + b"\x80\0\0" + b"\0\0\0\xff\xff\xff"
    for _ in range(frames):
        data += b"\x21\xf9\x04\x00\x0a\x00\x00\x00"            # 0.1 s per frame
        data += b"\x2c" + struct.pack("<HHHH", 0, 0, 1, 1) + b"\x00\x02\x02\x44\x01\x00"
    return data + b"\x3b"


def textured_scene(tmp_path, node, url):
    path = tmp_path / "scene.x3d"
    path.write_text(x3d(f'\n<Shape><Appearance>\n<{node} DEF="T" url="{url}"/></Appearance>'
                        '<Box/></Shape>'))
    return x3dtrace.load(path)


@pytest.mark.parametrize("name, data, why", [
    ("bomb.png", png_header_only(50_000, 50_000), "declares 2500000000 pixels"),
    ("wide.png", png_header_only(9000, 16), "9000x16, over the limit of 8192 per side"),
    ("canvas.gif", gif_canvas(65535, 65535), "declares 4294836225 pixels"),
    ("canvas2.gif", gif_canvas(12000, 12000), "12000x12000, over the limit"),
], ids=["png-2.5-gigapixels", "png-too-wide", "gif-65535-canvas", "gif-12000-canvas"])
def test_an_oversized_texture_is_a_warning_naming_file_and_node(tmp_path, name, data, why):
    (tmp_path / name).write_bytes(data)
    scene = textured_scene(tmp_path, "ImageTexture", name)
    start = time.perf_counter()
    with pytest.warns(X3DWarning) as record:
        image = scene.render(4, 4)
    assert time.perf_counter() - start < 5
    messages = [str(w.message) for w in record]
    assert any("scene.x3d:3: ImageTexture 'T'.url: " in m and name in m and why in m
               for m in messages), messages
    assert np.isfinite(image).all()


def test_check_image_size_reads_the_header_only(tmp_path):
    from x3dtrace.textures.image import check_image_size

    path = tmp_path / "bomb.png"
    path.write_bytes(png_header_only(50_000, 50_000))
    with pytest.raises(X3DError, match=r"bomb\.png: image bomb\.png declares 2500000000 "
                                       r"pixels .*over the limit of 67108864 texels"):
        check_image_size(path)
    small = tmp_path / "small.png"
    small.write_bytes(png_header_only(300, 200))          # its pixel data is truncated
    header = check_image_size(small, limit=60_000, max_side=None)
    assert (header.width, header.height, header.frames) == (300, 200, 1)
    with pytest.raises(X3DError, match=r"reference image small\.png is 300x200 = 60000 "
                                       r"texels, over the limit of 59999"):
        check_image_size(small, limit=59_999, what="reference image")
    gif = tmp_path / "frames.gif"
    gif.write_bytes(gif_canvas(100, 100, frames=7))
    assert check_image_size(gif, frames=True).frames == 7
    with pytest.raises(X3DError, match=r"100x100 × 7 frames = 70000 texels"):
        check_image_size(gif, limit=69_999, frames=True)
    with pytest.raises(X3DError, match=r"cannot read image notes\.png"):
        (tmp_path / "notes.png").write_text("not an image")
        check_image_size(tmp_path / "notes.png")


def test_a_huge_canvas_movie_is_refused_before_ffmpeg_decodes_it(tmp_path):
    pytest.importorskip("imageio_ffmpeg")
    (tmp_path / "canvas.gif").write_bytes(gif_canvas(12000, 12000))
    scene = textured_scene(tmp_path, "MovieTexture", "canvas.gif")
    start = time.perf_counter()
    with pytest.warns(X3DWarning) as record:
        scene.render(4, 4)
    # ffmpeg decoding such a canvas takes seconds and gigabytes; the header check none.
    assert time.perf_counter() - start < 1.5
    messages = [str(w.message) for w in record]
    assert any("scene.x3d:3: MovieTexture 'T'.url: movie canvas.gif is 12000x12000" in m
               for m in messages), messages


def test_a_movie_with_too_many_frames_is_refused(tmp_path, monkeypatch):
    pytest.importorskip("imageio_ffmpeg")
    from x3dtrace.textures import movies

    (tmp_path / "many.gif").write_bytes(gif_canvas(64, 64, frames=20))
    monkeypatch.setattr(movies, "MAX_MOVIE_TEXELS", 64 * 64 * 19)
    with pytest.raises(X3DError, match=r"movie many\.gif is 64x64 × 20 frames"):
        movies.info(tmp_path / "many.gif")
    monkeypatch.setattr(movies, "MAX_MOVIE_TEXELS", 64 * 64 * 20)
    assert movies.info(tmp_path / "many.gif").size == (64, 64)


def test_a_float_texture_with_nan_is_a_warning_not_an_internal_error(tmp_path):
    from PIL import Image

    data = np.full((4, 4), 100.0, np.float32)
    data[1, 1], data[2, 2] = np.nan, np.inf
    Image.fromarray(data, mode="F").save(tmp_path / "float.tif")
    path = tmp_path / "scene.x3d"
    path.write_text(x3d('<Viewpoint position="0 0 3"/>\n<Shape><Appearance>\n<ImageTexture '
                        'DEF="T" url="float.tif"/></Appearance><Box/></Shape>'))
    with pytest.warns(X3DWarning, match=r"scene\.x3d:3: ImageTexture 'T'\.url: texture "
                                        r"float\.tif has 2 NaN or infinite texel\(s\)"):
        image = x3dtrace.load(path).render(16, 16)
    assert np.isfinite(image).all()
