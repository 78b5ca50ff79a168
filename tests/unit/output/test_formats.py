"""Still formats from the suffix, metadata, and GIF palettes (issue #15 items 1 and 5).

What is pinned, with references made here rather than by the code under test:

* the first bytes of each file are its suffix's format (PNG 89 50 4E 47, EXR 76 2F 31
  01, JPEG FF D8 FF, WebP RIFF....WEBP, TIFF II*\\0);
* the pixels read back within the format's precision: EXR equal to the float32 image,
  unclamped (read with OpenEXR itself); 16-bit PNG and TIFF equal to
  round(clamp(x, 0, 1)·65535), decoded by the small readers below, written from the
  PNG and TIFF specifications (CRCs, filters 0-4, the horizontal predictor), and by
  pillow at 8 bits (the high byte); 8-bit PNG and TIFF exactly; JPEG and WebP within
  a few levels on a smooth image;
* metadata round-trips in every format, and an unknown suffix, a bit depth, a
  quality or alpha a format does not take are one-line errors that write nothing;
* a GIF's frames share one palette (at most 256 colours over the whole file) and
  stay within 3 levels of the PNG frames on the demo scene.
"""

import io
import struct
import sys
import zlib

import numpy as np
import pytest
from numpy.testing import assert_array_equal
from PIL import Image

import x3dtrace
from tests.conftest import SCENES
from x3dtrace import X3DError
from x3dtrace._version import __version__
from x3dtrace.output import image as output
from x3dtrace.output import palette
from x3dtrace.output.image import encode_animation, output_spec, read_metadata, save

OpenEXR = pytest.importorskip("OpenEXR", reason="the exr extra is not installed")

MAGIC = {".png": b"\x89PNG", ".exr": b"\x76\x2f\x31\x01", ".jpg": b"\xff\xd8\xff",
         ".jpeg": b"\xff\xd8\xff", ".tif": b"II*\x00", ".tiff": b"II*\x00"}


def linear(h=9, w=13, seed=0):
    """(h, w, 3) float32 linear colour reaching below 0 and above 1 (as renders do)."""
    return np.random.default_rng(seed).normal(0.5, 0.7, (h, w, 3)).astype(np.float32)


def coverage(h=9, w=13, seed=1):
    return np.random.default_rng(seed).random((h, w)).astype(np.float32)


def smooth(h=32, w=48):
    """A smooth linear image (JPEG's and WebP's kind of picture)."""
    y, x = np.mgrid[0:h, 0:w] / np.array([h, w])[:, None, None]
    return np.stack([x, y, 0.5 + 0.4 * np.sin(6 * x * y)], axis=-1).astype(np.float32)


def quantised(x, bits):
    """round(clamp(x, 0, 1)·(2^bits − 1)), computed here in float64."""
    top = 2 ** bits - 1
    return np.round(np.clip(np.asarray(x, np.float64), 0.0, 1.0) * top).astype(
        np.uint16 if bits == 16 else np.uint8)


# -- independent readers -----------------------------------------------------------------
def read_png(data: bytes) -> tuple[int, int, np.ndarray]:
    """(bit depth, colour type, (h, w, c) samples) of an RGB(A) PNG, decoded per the
    specification: chunk CRCs checked, IDAT inflated, filters 0-4 undone."""
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    pos, idat, header = 8, b"", None
    while True:
        (length,) = struct.unpack(">I", data[pos:pos + 4])
        kind, body = data[pos + 4:pos + 8], data[pos + 8:pos + 8 + length]
        (crc,) = struct.unpack(">I", data[pos + 8 + length:pos + 12 + length])
        assert crc == zlib.crc32(kind + body), kind
        pos += 12 + length
        if kind == b"IHDR":
            header = struct.unpack(">IIBBBBB", body)
        elif kind == b"IDAT":
            idat += body
        elif kind == b"IEND":
            break
    w, h, depth, colour, _, _, interlace = header
    assert interlace == 0
    c = {2: 3, 6: 4}[colour]
    bpp = c * depth // 8
    raw = zlib.decompress(idat)
    stride = w * bpp
    out = np.zeros((h, stride), np.int64)
    prev = np.zeros(stride, np.int64)
    for y in range(h):
        kind = raw[y * (stride + 1)]
        line = np.frombuffer(raw, np.uint8, stride, y * (stride + 1) + 1).astype(np.int64)
        cur = np.zeros(stride, np.int64)
        for i in range(stride):
            a = cur[i - bpp] if i >= bpp else 0
            b = prev[i]
            cc = prev[i - bpp] if i >= bpp else 0
            if kind == 0:
                pred = 0
            elif kind == 1:
                pred = a
            elif kind == 2:
                pred = b
            elif kind == 3:
                pred = (a + b) // 2
            else:
                p = a + b - cc
                pa, pb, pc = abs(p - a), abs(p - b), abs(p - cc)
                pred = a if pa <= pb and pa <= pc else b if pb <= pc else cc
            cur[i] = (line[i] + pred) % 256
        out[y], prev = cur, cur
    samples = out.astype(np.uint8).reshape(h, w, bpp)
    if depth == 16:
        samples = samples.reshape(h, w, c, 2)
        return depth, colour, (samples[..., 0].astype(np.uint16) << 8) | samples[..., 1]
    return depth, colour, samples.reshape(h, w, c)


def read_tiff(data: bytes) -> tuple[dict, np.ndarray]:
    """(tags, (h, w, c) samples) of a little-endian chunky RGB(A) TIFF with deflate or no
    compression and predictor 1 or 2, decoded per TIFF 6.0."""
    assert data[:4] == b"II*\x00"
    (ifd,) = struct.unpack("<I", data[4:8])
    (count,) = struct.unpack("<H", data[ifd:ifd + 2])
    sizes = {2: 1, 3: 2, 4: 4}
    codes = {2: "s", 3: "H", 4: "I"}
    tags = {}
    for i in range(count):
        tag, kind, n = struct.unpack("<HHI", data[ifd + 2 + 12 * i:ifd + 10 + 12 * i])
        size = sizes[kind] * n
        at = ifd + 10 + 12 * i
        if size > 4:
            (at,) = struct.unpack("<I", data[at:at + 4])
        raw = data[at:at + size]
        tags[tag] = raw[:-1].decode() if kind == 2 else list(
            struct.unpack(f"<{n}{codes[kind]}", raw))
    w, h, c = tags[256][0], tags[257][0], tags[277][0]
    bits = tags[258]
    assert len(set(bits)) == 1 and tags[262] == [2] and tags.get(284, [1]) == [1]
    dtype = np.dtype("<u2") if bits[0] == 16 else np.dtype(np.uint8)
    rows = tags[278][0]
    strips = []
    for offset, length in zip(tags[273], tags[279]):
        chunk = data[offset:offset + length]
        strips.append(zlib.decompress(chunk) if tags[259] == [8] else chunk)
    samples = np.frombuffer(b"".join(strips), dtype).reshape(h, w, c)
    if tags.get(317, [1]) == [2]:
        parts = [np.cumsum(samples[r:r + rows], axis=1, dtype=dtype)
                 for r in range(0, h, rows)]
        samples = np.concatenate(parts)
    return tags, samples


# -- the bytes are what the suffix says ------------------------------------------------------
@pytest.mark.parametrize("name", ["s.png", "s.exr", "s.jpg", "s.jpeg", "s.webp", "s.tif",
                                  "s.tiff", "S.PNG", "s.Exr"])
def test_the_first_bytes_are_the_suffix_format(tmp_path, name):
    save(linear(), tmp_path / name)
    data = (tmp_path / name).read_bytes()
    suffix = name[1:].lower()
    if suffix == ".webp":
        assert data[:4] == b"RIFF" and data[8:12] == b"WEBP"
    else:
        assert data[:len(MAGIC[suffix])] == MAGIC[suffix]


def test_exr_holds_the_float32_image_exactly(tmp_path):
    color, alpha = linear(), coverage()
    color[0, 0] = [2.8, -0.25, 1e-8]                 # over 1, negative, tiny: kept
    save(color, tmp_path / "a.exr", alpha=alpha)
    f = OpenEXR.File(str(tmp_path / "a.exr"), separate_channels=True)
    channels = f.channels()
    assert sorted(channels) == ["A", "B", "G", "R"]
    for i, name in enumerate("RGB"):
        assert channels[name].pixels.dtype == np.float32
        assert_array_equal(channels[name].pixels, color[..., i])
    assert_array_equal(channels["A"].pixels, alpha)


def test_exr_at_16_bits_is_half_floats(tmp_path):
    color = linear()
    save(color, tmp_path / "h.exr", bit_depth=16)
    channels = OpenEXR.File(str(tmp_path / "h.exr"), separate_channels=True).channels()
    assert channels["R"].pixels.dtype == np.float16
    assert_array_equal(channels["G"].pixels, color[..., 1].astype(np.float16))


@pytest.mark.parametrize("alpha", [False, True])
def test_16_bit_png_is_round_of_65535_times_the_clamped_values(tmp_path, alpha):
    color, cover = linear(), coverage()
    color[0, 0] = [np.nan, np.inf, -np.inf]           # → 0, 65535, 0, as at 8 bits
    save(color, tmp_path / "a.png", bit_depth=16, alpha=cover if alpha else None)
    data = (tmp_path / "a.png").read_bytes()
    depth, colour, samples = read_png(data)
    assert (depth, colour) == (16, 6 if alpha else 2)
    expected = quantised(np.nan_to_num(color, nan=0.0, posinf=1.0, neginf=0.0), 16)
    assert_array_equal(samples[..., :3], expected)
    if alpha:
        assert_array_equal(samples[..., 3], quantised(cover, 16))
    with Image.open(io.BytesIO(data)) as im:            # pillow reads it too, at 8 bits
        assert im.format == "PNG" and im.size == (13, 9)
        assert_array_equal(np.asarray(im)[..., :3], (expected >> 8).astype(np.uint8))


def test_8_bit_png_is_unchanged_and_the_16_bit_levels_agree_with_it(tmp_path):
    color = linear()
    save(color, tmp_path / "a8.png")
    depth, _, samples = read_png((tmp_path / "a8.png").read_bytes())
    assert depth == 8
    assert_array_equal(samples, quantised(color, 8))
    assert_array_equal(samples, x3dtrace.to_8bit(color))          # today's to_8bit


@pytest.mark.parametrize("bits", [8, 16])
@pytest.mark.parametrize("alpha", [False, True])
def test_tiff_round_trips_at_8_and_16_bits(tmp_path, bits, alpha):
    color, cover = linear(40, 21), coverage(40, 21)       # several strips
    save(color, tmp_path / "a.tif", bit_depth=bits, alpha=cover if alpha else None)
    data = (tmp_path / "a.tif").read_bytes()
    tags, samples = read_tiff(data)
    assert tags[258] == [bits] * (4 if alpha else 3)
    assert_array_equal(samples[..., :3], quantised(color, bits))
    if alpha:
        assert tags[338] == [2]                             # unassociated alpha
        assert_array_equal(samples[..., 3], quantised(cover, bits))
    with Image.open(io.BytesIO(data)) as im:
        assert im.format == "TIFF" and im.mode == ("RGBA" if alpha else "RGB")
        seen = np.asarray(im)
    top = quantised(color, bits) if bits == 8 else (quantised(color, 16) >> 8)
    assert_array_equal(seen[..., :3], top.astype(np.uint8))


@pytest.mark.parametrize("suffix, alpha", [(".jpg", False), (".webp", False), (".webp", True)])
def test_jpeg_and_webp_are_close_and_quality_matters(tmp_path, suffix, alpha):
    color = smooth()
    cover = np.linspace(0, 1, 32 * 48).reshape(32, 48).astype(np.float32) if alpha else None
    save(color, tmp_path / f"q90{suffix}", alpha=cover)
    save(color, tmp_path / f"q20{suffix}", alpha=cover, quality=20)
    with Image.open(tmp_path / f"q90{suffix}") as im:
        got = np.asarray(im.convert("RGBA" if alpha else "RGB")).astype(int)
    assert np.abs(got[..., :3] - quantised(color, 8)).mean() < 2.5
    if alpha:
        assert np.abs(got[..., 3] - quantised(cover, 8)).mean() < 2.5
    assert (tmp_path / f"q20{suffix}").stat().st_size < (tmp_path / f"q90{suffix}").stat().st_size


# -- metadata ------------------------------------------------------------------------------
META = {"scene": "/tmp/caf\u00e9/sc\u00e8ne.x3d", "time": 0.1 + 0.2, "spp": 4,
        "viewpoint": None, "size": [13, 9], "options": {"shadows": "all", "fov": 0.785}}


@pytest.mark.parametrize("name, kw", [
    ("a.png", {}), ("a.png", {"bit_depth": 16}), ("a.jpg", {}), ("a.jpeg", {}),
    ("a.webp", {}), ("a.tif", {}), ("a.tiff", {"bit_depth": 16}), ("a.exr", {}),
    ("a.exr", {"bit_depth": 16})])
def test_metadata_round_trips_in_every_format(tmp_path, name, kw):
    save(linear(), tmp_path / name, metadata=META, **kw)
    assert read_metadata(tmp_path / name) == {"x3dtrace": __version__, **META}
    (tmp_path / "renamed.bin").write_bytes((tmp_path / name).read_bytes())
    assert read_metadata(tmp_path / "renamed.bin")["time"] == 0.1 + 0.2   # by content


def test_metadata_is_where_other_programs_look(tmp_path):
    save(linear(), tmp_path / "a.png", metadata={"k": 1})
    save(linear(), tmp_path / "a.jpg", metadata={"k": 1})
    with Image.open(tmp_path / "a.png") as im:
        assert im.text["Software"] == f"x3dtrace {__version__}"
        assert '"k":1' in im.text["x3dtrace"]
    with Image.open(tmp_path / "a.jpg") as im:
        exif = im.getexif()
        assert exif[0x0131] == f"x3dtrace {__version__}" and '"k":1' in exif[0x010E]
    save(linear(), tmp_path / "a.exr", metadata={"k": 1})
    header = OpenEXR.File(str(tmp_path / "a.exr"), header_only=True).header()
    assert '"k":1' in header["x3dtrace"]


def test_files_without_metadata_and_files_that_are_not_images(tmp_path):
    Image.new("RGB", (3, 2)).save(tmp_path / "plain.png")
    Image.new("RGB", (3, 2)).save(tmp_path / "plain.jpg")
    exif = Image.Exif()
    exif[0x010E] = "a holiday photo"                        # another program's text
    Image.new("RGB", (3, 2)).save(tmp_path / "other.jpg", exif=exif.tobytes())
    for name in ("plain.png", "plain.jpg", "other.jpg"):
        assert read_metadata(tmp_path / name) == {}
    save(linear(), tmp_path / "bare.exr")
    assert read_metadata(tmp_path / "bare.exr") == {"x3dtrace": __version__}
    (tmp_path / "scene.x3d").write_text("<X3D/>")
    with pytest.raises(X3DError, match=r"cannot read the metadata of .*scene\.x3d: it is not "
                                       "a PNG, JPEG, WebP, TIFF or OpenEXR file"):
        read_metadata(tmp_path / "scene.x3d")
    with pytest.raises(X3DError, match=r"cannot read .*missing\.png"):
        read_metadata(tmp_path / "missing.png")
    (tmp_path / "cut.png").write_bytes((tmp_path / "plain.png").read_bytes()[:20])
    assert read_metadata(tmp_path / "cut.png") == {}                      # no text chunk


# -- what is refused, before anything is written --------------------------------------------
@pytest.mark.parametrize("name, kw, message", [
    ("a.bmp", {}, (r"cannot write .*a\.bmp: \.bmp is not an image format x3dtrace writes "
                   r"\(use one of \.exr, \.jpeg, \.jpg, \.png, \.tif, \.tiff, \.webp\)")),
    ("a", {}, r"cannot write .*a: no file suffix to say the image format"),
    ("a.jpg", {"bit_depth": 16}, (r"JPEG holds 8 bits per channel, not 16 \(16 bits: "
                                  r"\.png, \.tif, \.tiff, \.exr\)")),
    ("a.png", {"bit_depth": 32}, r"PNG holds 8 or 16 bits per channel, not 32"),
    ("a.png", {"quality": 80}, r"a quality applies to JPEG and WebP, not PNG"),
    ("a.jpg", {"quality": 0}, r"the quality is a whole number from 1 to 100, not 0"),
    ("a.webp", {"quality": 101}, r"from 1 to 100, not 101"),
    ("a.jpg", {"alpha": np.ones((9, 13))}, r"JPEG has no alpha channel \(with alpha: "),
])
def test_a_format_that_does_not_fit_is_one_line_and_writes_nothing(tmp_path, name, kw,
                                                                   message):
    with pytest.raises(X3DError, match=message) as info:
        save(linear(), tmp_path / name, **kw)
    assert "\n" not in str(info.value)
    assert list(tmp_path.iterdir()) == []


def test_exr_without_openexr_names_the_extra(tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "OpenEXR", None)           # import fails
    with pytest.raises(X3DError) as info:
        save(linear(), tmp_path / "a.exr")
    assert str(info.value) == ("writing .exr needs the OpenEXR package: pip install "
                               "'x3dtrace[exr]'")
    assert list(tmp_path.iterdir()) == []
    save(linear(), tmp_path / "a.png")                           # the others need nothing


def test_output_spec_and_its_key():
    assert output_spec("a.png") == output.OutputSpec(".png", 8, None)
    assert output_spec("A.JPG").key == "jpeg8q90"
    assert output_spec("a.webp", quality=70).key == "webp8q70"
    assert output_spec("a.tiff", 16).key == "tiff16"
    assert output_spec("a.exr").key == "exr32" and output_spec("a.exr", 16).key == "exr16"


def test_the_api_names():
    assert x3dtrace.save is save and x3dtrace.read_metadata is read_metadata
    assert "save" in x3dtrace.__all__ and "read_metadata" in x3dtrace.__all__


# -- GIF: one palette, dithered ------------------------------------------------------------
def gif_frames(data: bytes, count: int) -> list[np.ndarray]:
    """The RGB frame shown for each of ``count`` equal-duration frames (pillow merges
    identical neighbours into one longer frame)."""
    out, starts, t = [], [], 0
    with Image.open(io.BytesIO(data)) as im:
        for k in range(im.n_frames):
            im.seek(k)
            out.append(np.asarray(im.convert("RGB")).astype(int))
            starts.append(t)
            t += im.info["duration"]
    step = t / count
    return [out[max(i for i, s in enumerate(starts) if s <= j * step + 1e-9)]
            for j in range(count)]


def test_a_gif_of_the_demo_is_within_3_levels_of_its_png_frames(tmp_path):
    """The issue's measure, on a small sequence: mean absolute error per channel of the
    GIF frames against the PNG frames, in 8-bit levels (goal ≤ 3).  At this size
    pillow's default palette gives 1.72, and 1.09 after a 3×3 blur (the bands); this
    gives 1.56 and 0.60."""
    from x3dtrace.output.sequence import SequenceJob, parse_output, render_sequence

    job = SequenceJob(SCENES / "demo.x3d", 96, 72, spp=4, options={"threads": 1})
    times = [0.0, 0.5, 1.0]
    render_sequence(job, times, parse_output(str(tmp_path / "f_%d.png")))
    render_sequence(job, times, parse_output(tmp_path / "a.gif"), fps=2)
    pngs = [np.asarray(Image.open(tmp_path / f"f_{k}.png").convert("RGB")).astype(int)
            for k in range(3)]
    gifs = gif_frames((tmp_path / "a.gif").read_bytes(), 3)
    assert len(np.unique(pngs[0].reshape(-1, 3), axis=0)) > 1000      # a real test of it
    errors = [np.abs(g - p).mean() for g, p in zip(gifs, pngs)]
    assert max(errors) <= 3.0, errors

    def blur(a):
        p = np.pad(a.astype(float), ((1, 1), (1, 1), (0, 0)), mode="edge")
        return sum(p[i:i + a.shape[0], j:j + a.shape[1]] for i in range(3) for j in range(3)) / 9

    blurred = [np.abs(blur(g) - blur(p)).mean() for g, p in zip(gifs, pngs)]
    assert max(blurred) <= 0.85, blurred                # dithered: no bands


def test_gif_frames_share_one_palette_made_from_every_frame():
    """Frames of different hues: one palette for all means at most 256 colours in the
    whole file, and each frame's colours still come out close (dithered)."""
    y, x = np.mgrid[0:40, 0:60] / np.array([40.0, 60.0])[:, None, None]
    frames = []
    for k in range(4):                      # each frame a gradient of its own colours
        rgb = np.stack([x * (k == 0) + y * (k == 2), x * (k == 1) + y * (k == 3),
                        0.5 * x + 0.5 * y * (k % 2)], axis=-1)
        frames.append(quantised(rgb, 8))
    data = encode_animation(frames, ".gif", [100] * 4)
    shown = gif_frames(data, 4)
    colours = np.unique(np.concatenate([s.reshape(-1, 3) for s in shown]), axis=0)
    assert len(colours) <= 256
    # four frames of different hues share 256 colours: about 2-3 levels each (pillow's
    # per-frame palettes give 0-2, with 819 colours in all and bands)
    assert all(np.abs(s - f.astype(int)).mean() <= 3.5 for s, f in zip(shown, frames))


def test_a_gif_with_few_colours_is_exact_and_the_palette_is_the_same_every_time():
    levels = np.array([0, 37, 90, 255], np.uint8)
    frames = [levels[np.random.default_rng(k).integers(0, 4, (6, 7, 3))] for k in range(3)]
    data = encode_animation(frames, ".gif", [50] * 3)
    for shown, frame in zip(gif_frames(data, 3), frames):
        assert_array_equal(shown, frame)
    many = [quantised(smooth(20, 30) * (0.5 + 0.25 * k), 8) for k in range(3)]
    assert_array_equal(palette.gif_palette(many), palette.gif_palette(many))
    assert encode_animation(many, ".gif", [50] * 3) == encode_animation(many, ".gif", [50] * 3)
    assert len(palette.gif_palette(many)) <= 256
