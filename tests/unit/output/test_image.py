"""The image encoders (x3dtrace.output.image): one encoder per format, used by every writer.

What is pinned: a PNG's magic number, its mode (RGB or RGBA, 8 bits), pixel values
coming back exactly, the same bytes from every writer (stills, sequence frame files,
passes, heat maps, the cluster's frame task), and the animated containers' frames and
durations.  The other formats, metadata and GIF palettes: test_formats.py.
"""

import io

import numpy as np
import pytest
from numpy.testing import assert_array_equal
from PIL import Image

import x3dtrace
from tests.conftest import SCENES
from x3dtrace import X3DError
from x3dtrace.output import sequence
from x3dtrace.output.image import (
    ANIMATIONS,
    ENCODERS,
    encode,
    encode_animation,
    read_metadata,
    save_png,
    to_8bit,
    to_8bit_image,
    write_animation,
    write_image,
)

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def noise(h=7, w=11, c=3, seed=0):
    """(h, w, c) uint8 covering 0 and 255 as well as random levels."""
    image = np.random.default_rng(seed).integers(0, 256, (h, w, c), dtype=np.uint8)
    image[0, 0], image[0, 1] = 0, 255
    return image


def decoded(data: bytes):
    with Image.open(io.BytesIO(data)) as im:
        return im.format, im.mode, np.asarray(im)


# -- stills ------------------------------------------------------------------------------------
@pytest.mark.parametrize("channels, mode", [(3, "RGB"), (4, "RGBA")])
def test_png_is_8_bit_and_round_trips_exactly(channels, mode):
    image = noise(c=channels)
    data = encode(image, ".png")
    assert data[:8] == PNG_MAGIC
    assert data[24:26] == bytes([8, 2 if channels == 3 else 6])   # IHDR bit depth, colour type
    fmt, got_mode, pixels = decoded(data)
    assert (fmt, got_mode) == ("PNG", mode)
    assert pixels.dtype == np.uint8
    assert_array_equal(pixels, image)


@pytest.mark.parametrize("format", [".png", "png", ".PNG", "PNG", "out/frame.png"])
def test_format_is_a_suffix_or_a_path(format):
    assert encode(noise(), format) == encode(noise(), ".png")


def test_write_image_writes_encode_bytes_atomically(tmp_path):
    image = noise(c=4)
    target = tmp_path / "sub" / "a.png"
    write_image(target, image)                                   # format from the suffix
    assert target.read_bytes() == encode(image, ".png")
    write_image(tmp_path / "named.bin", image, ".png")            # an explicit format wins
    assert (tmp_path / "named.bin").read_bytes() == encode(image, ".png")
    assert sorted(p.name for p in tmp_path.rglob("*")) == ["a.png", "named.bin", "sub"]


def test_save_png_is_write_image_of_to_8bit_image(tmp_path):
    rng = np.random.default_rng(3)
    color = rng.normal(0.5, 0.6, (9, 13, 3)).astype(np.float32)   # out of range on purpose
    alpha = rng.random((9, 13))
    for a in (None, alpha):
        save_png(color, tmp_path / "still.bin", alpha=a)           # PNG whatever the suffix
        data = (tmp_path / "still.bin").read_bytes()
        assert data == encode(to_8bit_image(color, a), ".png")
        _, mode, pixels = decoded(data)
        assert mode == ("RGB" if a is None else "RGBA")
        assert_array_equal(pixels[..., :3], to_8bit(color))
        if a is not None:
            assert_array_equal(pixels[..., 3], to_8bit(alpha))


@pytest.mark.parametrize("name", ["still.jpg", "still.EXR", "still.tif", "still.webp"])
def test_save_png_refuses_a_name_of_another_format(tmp_path, name):
    with pytest.raises(X3DError, match=rf"cannot write .*{name}: save_png writes PNG.*"
                                       r"x3dtrace\.save"):
        save_png(np.zeros((2, 2, 3)), tmp_path / name)
    assert list(tmp_path.iterdir()) == []


def test_to_8bit_image_shapes():
    color = np.full((2, 3, 3), 0.5)
    assert to_8bit_image(color).shape == (2, 3, 3)
    rgba = to_8bit_image(color, np.ones((2, 3)))
    assert rgba.shape == (2, 3, 4) and rgba.dtype == np.uint8
    assert (rgba[..., 3] == 255).all() and (rgba[..., :3] == 128).all()


def test_unknown_format_and_wrong_arrays_are_refused(tmp_path):
    with pytest.raises(X3DError, match=r"cannot write \.tga images .*\.png"):
        encode(noise(), ".tga")
    with pytest.raises(X3DError, match="without a suffix"):
        write_image(tmp_path / "noext", noise())
    for bad in (noise().astype(np.float32), noise()[..., 0], noise(c=2)):
        with pytest.raises(ValueError, match=r"\(h, w, 3\) or \(h, w, 4\) uint8"):
            encode(bad, ".png")
    with pytest.raises(ValueError, match=r"JPEG is an .* uint8 array"):
        write_image(tmp_path / "x.jpg", noise().astype(np.uint16))     # 16 bits: PNG, TIFF
    with pytest.raises(ValueError, match=r"OpenEXR is an .* float32 or float16 array"):
        write_image(tmp_path / "x.exr", noise())
    assert list(tmp_path.iterdir()) == []                           # no file, no temporary


def test_the_table_is_keyed_by_lower_case_suffix():
    for table in (ENCODERS, ANIMATIONS):
        assert all(s.startswith(".") and s == s.lower() for s in table)
    # the sequence's containers are the image module's, plus mp4
    assert {s: c for s, c in sequence.CONTAINERS.items() if s != ".mp4"} == {
        s: (a.format, a.alpha) for s, a in ANIMATIONS.items()}


# -- every writer calls the one encoder --------------------------------------------------------
def test_writers_produce_the_encoder_bytes(tmp_path):
    from x3dtrace.diagnostics.compare import write_heatmap
    from x3dtrace.diagnostics.passes import save_arrays, visualise

    scene = x3dtrace.load(SCENES / "demo.x3d")
    result = scene.render_result(16, 12, spp=1, threads=1)
    rgba = to_8bit_image(result.color, result.alpha)

    job = sequence.SequenceJob(SCENES / "demo.x3d", 16, 12, spp=1, options={"threads": 1},
                               alpha=True)
    sequence.render_sequence(job, [0.0], sequence.parse_output(str(tmp_path / "f_%d.png")),
                             scene=scene)
    meta = read_metadata(tmp_path / "f_0.png")                  # frames carry metadata
    assert meta["time"] == 0.0 and meta["size"] == [16, 12] and meta["alpha"] is True
    assert (tmp_path / "f_0.png").read_bytes() == encode(rgba, ".png", metadata=meta)

    depth = np.linspace(1.0, 2.0, 12 * 16).reshape(12, 16)
    depth[0, 0] = np.inf
    save_arrays("depth", depth, None, tmp_path / "pass.png")
    assert (tmp_path / "pass.png").read_bytes() == encode(visualise("depth", depth), ".png")

    other = noise(12, 16)
    write_heatmap(rgba[..., :3], other, tmp_path / "heat.png")
    _, mode, _ = decoded((tmp_path / "heat.png").read_bytes())
    assert mode == "RGB"


def test_cluster_frame_task_returns_the_encoder_bytes():
    pytest.importorskip("distributed")
    from x3dtrace._version import __version__
    from x3dtrace.output.cluster import ClusterJob, render_frame

    path = (SCENES / "cube.x3d").resolve()
    spec = ClusterJob(digest="d", scene=str(path), allow_outside=(), shared=False,
                      client_root=str(path.parent), width=16, height=12, spp=1,
                      options={"threads": 1}, alpha=True, encode="png", version=__version__)
    frame = render_frame(spec, 0, 0.0, None)
    assert frame.error is None
    result = x3dtrace.load(SCENES / "cube.x3d").render_result(16, 12, spp=1, threads=1)
    assert frame.data == encode(to_8bit_image(result.color, result.alpha), ".png")


# -- animated containers -----------------------------------------------------------------------
def frames_of(count, channels, colours=False):
    if colours:                       # few colours, so GIF's palette keeps them exactly
        levels = np.array([0, 85, 170, 255], np.uint8)
        return [np.broadcast_to(levels[[k % 4, (k + 1) % 4, (k + 2) % 4]], (5, 6, 3)).copy()
                for k in range(count)]
    return [noise(5, 6, channels, seed=k) for k in range(count)]


@pytest.mark.parametrize("suffix, channels", [(".apng", 3), (".apng", 4), (".webp", 3),
                                              (".webp", 4), (".gif", 3)])
def test_animation_frames_and_durations_round_trip(suffix, channels):
    container = ANIMATIONS[suffix]
    frames = frames_of(3, channels, colours=suffix == ".gif")
    durations = [40, 50, 40] if container.unit_ms == 10 else [41, 42, 43]
    data = encode_animation(frames, suffix, durations)
    with Image.open(io.BytesIO(data)) as im:
        assert im.format == container.format and im.n_frames == 3
        assert im.info.get("loop") == 0
        for k, frame in enumerate(frames):
            im.seek(k)
            im.load()                           # WebP reports a frame's duration once read
            assert im.info["duration"] == durations[k]
            got = np.asarray(im.convert("RGBA" if channels == 4 else "RGB"))
            if channels == 4 and suffix == ".webp":
                # lossless WebP keeps no colour where alpha is 0 (pillow's exact=False)
                assert_array_equal(got[..., 3], frame[..., 3])
                seen = frame[..., 3] > 0
                assert_array_equal(got[seen], frame[seen])
            else:
                assert_array_equal(got, frame)


def test_write_animation_is_encode_animation_atomically(tmp_path):
    frames = frames_of(2, 3)
    write_animation(tmp_path / "a.apng", frames, [40, 40])
    assert (tmp_path / "a.apng").read_bytes() == encode_animation(frames, ".apng", [40, 40])
    with pytest.raises(X3DError, match="no alpha"):
        write_animation(tmp_path / "b.gif", frames_of(2, 4), [40, 40])
    with pytest.raises(X3DError, match="no frames"):
        write_animation(tmp_path / "c.webp", [], [])
    with pytest.raises(X3DError, match=r"cannot write \.png animations"):
        encode_animation(frames, ".png", [40, 40])
    with pytest.raises(ValueError, match="durations"):
        encode_animation(frames, ".gif", [40])
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.apng"]
