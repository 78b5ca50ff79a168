"""What the texture cache holds and charges (issue #17, bounded memory): a movie keeps its
last two decoded frames, not every frame an animation showed; each texture a frame shows is
charged to the memory budget, a new one from its header before it is decoded."""

import numpy as np
import pytest
from PIL import Image

import x3dtrace
from tests.conftest import x3d
from x3dtrace.model import memory
from x3dtrace.textures import texture as tx

imageio_ffmpeg = pytest.importorskip(
    "imageio_ffmpeg", reason="MovieTexture needs the video extra (imageio-ffmpeg)")


@pytest.fixture(scope="module")
def movie(tmp_path_factory):
    """Eight 16×16 frames at 1 frame per second, each its own grey."""
    path = tmp_path_factory.mktemp("movie") / "eight.mov"
    writer = imageio_ffmpeg.write_frames(str(path), (16, 16), fps=1, codec="png",
                                         pix_fmt_in="rgb24", pix_fmt_out="rgb24",
                                         macro_block_size=1)
    writer.send(None)
    for k in range(8):
        writer.send(np.full((16, 16, 3), 30 * k, np.uint8))
    writer.close()
    return path


def movie_frames(scene) -> list:
    return [key for key in scene._textures._entries if key[0] == "frame"]


def test_a_movie_keeps_its_last_two_frames(movie):
    scene = x3dtrace.loads(x3d(f'<Shape><Appearance><MovieTexture url=\'"{movie.name}"\' '
                               'loop="true"/></Appearance><Box/></Shape>'),
                           base_dir=movie.parent)
    for t in range(8):
        scene.render(4, 4, time=t + 0.5)
        assert len(movie_frames(scene)) == min(t + 1, tx.TextureCache.MOVIE_FRAMES)
    assert sorted(key[4] for key in movie_frames(scene)) == [6, 7]        # frame indices
    scene.render(4, 4, time=0.5)                                           # decoded again
    assert sorted(key[4] for key in movie_frames(scene)) == [0, 7]


def test_a_movie_frame_is_charged_before_it_is_decoded(movie, monkeypatch):
    from x3dtrace.textures import movies

    scene = x3dtrace.loads(x3d(f'<Shape><Appearance><MovieTexture DEF="film" '
                               f'url=\'"{movie.name}"\'/></Appearance><Box/></Shape>'),
                           base_dir=movie.parent)
    read = []
    monkeypatch.setattr(movies, "read_frame", lambda *a: read.append(a) or 1 / 0)
    # 16 × 16 × 3 channels × 8 bytes = 6,144 decoded, its pyramid 341 texels × 24 = 8,184:
    # 14,328 bytes (14 KiB), beside the 4×4 image and the Box, about 23 KB.
    with memory.budget(28_000), pytest.raises(x3dtrace.X3DError) as info:
        scene.render(4, 4)
    assert read == []
    assert "MovieTexture 'film'.url: MovieTexture eight.mov frame 0 (16x16) would take " \
           "14 KiB" in str(info.value)


def test_a_cached_texture_is_charged_at_its_size_each_frame(tmp_path):
    Image.new("RGB", (64, 32), (1, 2, 3)).save(tmp_path / "wall.png")
    scene = x3dtrace.loads(x3d("<Shape><Appearance><ImageTexture url='\"wall.png\"'/>"
                               "</Appearance><Box/></Shape>"), base_dir=tmp_path)
    charged = []
    for _ in range(2):
        with memory.budget(1 << 40) as budget:
            scene.render(4, 4)
        charged.append(budget.by_kind()["textures"])
    (texture,) = [t for k, t in scene._textures._entries.items() if k[0].endswith("wall.png")]
    # 64 × 32 RGB as float64 and its levels 32×16, 16×8, 8×4, 4×2, 2×1, 1×1: 2,731
    # texels × 24 bytes; the compiled lookup reads the same buffer (no second copy).
    assert texture.nbytes == 2731 * 24 == texture.data.nbytes
    assert texture.packed[0] is texture.data
    assert charged == [2731 * 24, 2731 * 24]


def test_the_pyramid_is_the_one_the_levels_were_made_of():
    rng = np.random.default_rng(7)
    image = rng.random((37, 20, 3))
    texture = tx.Texture.from_array(image)
    assert [lv.shape[:2] for lv in texture.levels] == [(37, 20), (18, 10), (9, 5), (4, 2),
                                                       (2, 1), (1, 1)]
    assert np.array_equal(texture.levels[0], image)
    # Each level is the box filter of the one before (rows, then columns; an odd row or
    # column left out), computed here on its own.
    for finer, coarser in zip(texture.levels, texture.levels[1:]):
        a = finer[: finer.shape[0] // 2 * 2] if finer.shape[0] > 1 else finer
        a = 0.5 * (a[0::2] + a[1::2]) if finer.shape[0] > 1 else a
        b = a[:, : a.shape[1] // 2 * 2] if a.shape[1] > 1 else a
        b = 0.5 * (b[:, 0::2] + b[:, 1::2]) if a.shape[1] > 1 else b
        assert np.array_equal(coarser, b)
    data = texture.packed[0]
    from x3dtrace.textures.kernels import pack_levels

    for ours, theirs in zip(texture.packed, pack_levels(list(texture.levels))):
        assert np.array_equal(ours, theirs)
    assert not data.flags.writeable
