"""Formats from the suffix on the command line: ``render -o``, ``render --pass``, ``animate``
patterns, their metadata, and ``--resume`` by metadata (issue #15 item 1).

References are made here: the float32 render from the API, the pass arrays from their
.npy files, the metadata from the options the test passed.
"""

import shutil

import numpy as np
import pytest
from numpy.testing import assert_array_equal
from PIL import Image

import x3dtrace
from tests.conftest import ROOT, SCENES
from x3dtrace._version import __version__

OpenEXR = pytest.importorskip("OpenEXR", reason="the exr extra is not installed")

SPLINE = ROOT / "scenes" / "spline.x3d"
SMALL = ["--size", "24x18", "--spp", "1", "--threads", "1"]


def exr(path) -> dict:
    return {name: c.pixels for name, c in
            OpenEXR.File(str(path), separate_channels=True).channels().items()}


def listing(folder) -> list[str]:
    return sorted(str(p.relative_to(folder)) for p in folder.rglob("*"))


# -- render -o -------------------------------------------------------------------------------
def test_render_writes_the_format_its_name_says(run, tmp_path):
    for name, extra in (("s.jpg", ["--quality", "80"]), ("s.webp", []), ("s.tif", []),
                        ("s16.tif", ["--bit-depth", "16"]), ("s16.png", ["--bit-depth", "16"]),
                        ("s.exr", [])):
        rc, out, err = run("render", SCENES / "demo.x3d", *SMALL, "-o", name, *extra)
        assert (rc, err) == (0, ""), err
        assert out.startswith(f"{name}: 24x18")
    with Image.open(tmp_path / "s.jpg") as im:
        assert im.format == "JPEG"
    with Image.open(tmp_path / "s.webp") as im:
        assert im.format == "WEBP"
    assert (tmp_path / "s16.tif").read_bytes()[:4] == b"II*\x00"
    assert (tmp_path / "s16.png").read_bytes()[24:26] == bytes([16, 2])   # IHDR: 16-bit RGB
    color = x3dtrace.load(SCENES / "demo.x3d").render(24, 18, spp=1, threads=1)
    assert color.max() > 1.0                                 # the demo's highlights
    channels = exr(tmp_path / "s.exr")
    assert_array_equal(np.stack([channels[c] for c in "RGB"], axis=-1), color)


def test_render_metadata_says_what_made_the_file(run, tmp_path):
    rc, _, err = run("render", SCENES / "demo.x3d", *SMALL, "--time", "0.25", "--viewpoint",
                     "Top", "--shadows", "all", "-o", "top.png")
    assert rc == 0, err
    meta = x3dtrace.read_metadata(tmp_path / "top.png")
    assert meta["x3dtrace"] == __version__
    assert meta["scene"] == str((SCENES / "demo.x3d").resolve())
    assert (meta["time"], meta["spp"], meta["viewpoint"], meta["size"]) == (0.25, 1, "Top",
                                                                           [24, 18])
    assert meta["options"]["shadows"] == "all" and meta["format"] == "png8"
    assert len(meta["options_digest"]) == 64 and len(meta["scene_sha256"]) == 64
    run("render", SCENES / "demo.x3d", *SMALL, "--time", "0.25", "--viewpoint", "Top",
        "-o", "x3d-shadows.png")
    other = x3dtrace.read_metadata(tmp_path / "x3d-shadows.png")
    assert other["options_digest"] != meta["options_digest"]
    run("render", SCENES / "demo.x3d", *SMALL, "--threads", "2", "--time", "0.25",
        "--viewpoint", "Top", "--shadows", "all", "-o", "threads.png")
    assert x3dtrace.read_metadata(tmp_path / "threads.png") == meta     # no pixel change


@pytest.mark.parametrize("args, message", [
    (["-o", "s.bmp"], "cannot write s.bmp: .bmp is not an image format x3dtrace writes"),
    (["-o", "s"], "cannot write s: no file suffix to say the image format"),
    (["-o", "s.jpg", "--bit-depth", "16"], "cannot write s.jpg: JPEG holds 8 bits"),
    (["-o", "s.png", "--quality", "50"], "cannot write s.png: a quality applies to JPEG"),
    (["-o", "s.jpg", "--alpha"], "cannot write s.jpg: JPEG has no alpha channel"),
    (["-o", "s.bmp", "--pass", "depth"], "cannot write s.bmp: .bmp is not an image format"),
    (["--pass", "normal", "-o", "n.exr", "--bit-depth", "8"],
     "cannot write n.exr: OpenEXR holds 32 or 16 bits"),
])
def test_render_refuses_a_format_before_rendering(run, tmp_path, args, message):
    rc, out, err = run("render", SCENES / "cube.x3d", *SMALL, *args)
    assert rc == 2 and out == ""
    (line,) = err.splitlines()
    assert line.startswith(f"error: {message}"), line
    assert listing(tmp_path) == []


@pytest.mark.parametrize("args", [["--quality", "0"], ["--quality", "x"],
                                  ["--bit-depth", "12"]])
def test_bad_format_numbers_are_usage_errors(run, args):
    rc, _, err = run("render", SCENES / "cube.x3d", *args, "-o", "s.jpg")
    assert rc == 2 and "render: error:" in err


# -- render --pass ---------------------------------------------------------------------------
def test_pass_exr_holds_every_channel_of_the_pass(run, tmp_path):
    for kind in ("depth", "position", "id", "uv", "normal"):
        rc, out, err = run("render", SCENES / "demo.x3d", *SMALL, "--pass", kind,
                           "-o", f"{kind}.exr")
        assert rc == 0, err
        assert out.split() == [f"{kind}.exr", f"{kind}.npy"] + (
            [f"{kind}.mask.npy"] if kind in ("position", "uv") else [])
        values = np.load(tmp_path / f"{kind}.npy")
        channels = exr(tmp_path / f"{kind}.exr")
        meta = x3dtrace.read_metadata(tmp_path / f"{kind}.exr")
        assert meta["pass"] == kind and meta["spp"] == 1 and meta["format"] == "exr32"
        if kind == "depth":
            assert sorted(channels) == ["Z"]
            assert_array_equal(channels["Z"], values.astype(np.float32))
            assert np.isinf(channels["Z"]).any() and np.isfinite(channels["Z"]).any()
        elif kind == "id":
            assert sorted(channels) == ["id"]
            assert_array_equal(channels["id"], values.astype(np.float32))
            assert (channels["id"] == -1).any() and (channels["id"] >= 0).any()
        else:
            names = {"position": "RGB", "normal": "RGB", "uv": "RG"}[kind]
            assert sorted(channels) == sorted(names + ("A" if kind != "normal" else ""))
            for i, name in enumerate(names):
                assert_array_equal(channels[name], values[..., i].astype(np.float32))
            if kind != "normal":
                mask = np.load(tmp_path / f"{kind}.mask.npy")
                assert_array_equal(channels["A"], mask.astype(np.float32))


def test_pass_pictures_take_the_suffix_and_bit_depth(run, tmp_path):
    rc, _, err = run("render", SCENES / "demo.x3d", *SMALL, "--pass", "normal",
                     "-o", "n.tif", "--bit-depth", "16")
    assert rc == 0, err
    values = np.load(tmp_path / "n.npy")
    with Image.open(tmp_path / "n.tif") as im:                   # pillow: the high byte
        assert im.format == "TIFF"
        high = np.asarray(im)
    expected16 = np.round(np.clip(values, 0, 1) * 65535).astype(np.uint16)
    assert_array_equal(high, (expected16 >> 8).astype(np.uint8))
    rc, _, err = run("render", SCENES / "demo.x3d", *SMALL, "--pass", "position",
                     "-o", "p.jpg")
    assert rc == 0, err                              # RGBA picture, JPEG has none: RGB
    with Image.open(tmp_path / "p.jpg") as im:
        assert im.format == "JPEG" and im.mode == "RGB"


# -- animate patterns ------------------------------------------------------------------------
@pytest.mark.parametrize("suffix", [".exr", ".tif", ".jpg", ".webp"])
def test_animate_writes_frames_in_the_pattern_format(run, tmp_path, suffix):
    rc, _, err = run("animate", SPLINE, *SMALL, "--fps", 4, "--start", 0.5, "--frames", 3,
                     "-q", "-o", f"f_%d{suffix}")
    assert rc == 0, err
    for k in range(3):
        meta = x3dtrace.read_metadata(tmp_path / f"f_{k}{suffix}")
        assert meta["time"] == 0.5 + k / 4 and meta["size"] == [24, 18]
    run("render", SPLINE, *SMALL, "--time", repr(0.5 + 2 / 4), "-o", f"still{suffix}")
    assert (tmp_path / f"f_2{suffix}").read_bytes() == (tmp_path / f"still{suffix}").read_bytes()
    if suffix == ".exr":
        color = x3dtrace.load(SPLINE).render(24, 18, spp=1, time=1.0, threads=1)
        channels = exr(tmp_path / "f_2.exr")
        assert_array_equal(np.stack([channels[c] for c in "RGB"], axis=-1), color)


@pytest.mark.parametrize("args, message", [
    (["-o", "f_%02d.bmp"], "frame files need an image suffix, one of .exr,"),
    (["-o", "f_%02d"], "frame files need an image suffix"),
    (["-o", "f_%02d.jpg", "--bit-depth", "16"], "cannot write f_%02d.jpg: JPEG holds 8 bits"),
    (["-o", "f_%02d.jpg", "--alpha"], "JPEG has no alpha channel"),
    (["-o", "a.gif", "--bit-depth", "16"], "animation files hold 8 bits per channel"),
    (["-o", "a.gif", "--quality", "50"], "a quality applies to .webp animations"),
])
def test_animate_refuses_a_format_before_rendering(run, tmp_path, args, message):
    rc, out, err = run("animate", SPLINE, *SMALL, "--frames", 2, *args)
    assert rc == 2 and out == ""
    (line,) = err.splitlines()
    assert line.startswith("error: ") and message in line, line
    assert listing(tmp_path) == []


def test_a_lossy_webp_animation_with_a_quality(run, tmp_path):
    for name, extra in (("lossless.webp", []), ("lossy.webp", ["--quality", "30"])):
        assert run("animate", SPLINE, "--size", "64x48", "--spp", "1", "--frames", 3, "-q",
                   "-o", name, *extra)[0] == 0
    assert (tmp_path / "lossy.webp").stat().st_size < (tmp_path / "lossless.webp").stat().st_size


# -- --resume by metadata --------------------------------------------------------------------
def resumed(out: str) -> int:
    """Frames the summary line says were already there."""
    text = out.split(" already there")[0] if "already there" in out else ""
    return int(text.rsplit("(", 1)[1]) if text else 0


def test_resume_re_renders_a_frame_whose_metadata_differs(run, tmp_path):
    shutil.copy(SPLINE, tmp_path / "s.x3d")
    base = ["animate", "s.x3d", "--size", "24x18", "--threads", "1", "--frames", 3,
            "-o", "f_%d.png"]
    assert run(*base, "--spp", 1)[0] == 0
    first = {k: (tmp_path / f"f_{k}.png").read_bytes() for k in range(3)}
    rc, out, _ = run(*base, "--spp", 1, "--resume")                 # the same run: kept
    assert rc == 0 and resumed(out) == 3

    # frame 1 replaced by the same frame rendered with other options
    run("render", "s.x3d", "--size", "24x18", "--threads", "1", "--spp", 4,
        "--time", repr(1 / 24), "-o", "f_1.png")
    assert x3dtrace.read_metadata(tmp_path / "f_1.png")["spp"] == 4
    rc, out, _ = run(*base, "--spp", 1, "--resume")
    assert rc == 0 and resumed(out) == 2
    assert {k: (tmp_path / f"f_{k}.png").read_bytes() for k in range(3)} == first

    rc, out, _ = run(*base, "--spp", 2, "--resume")                 # other options: all
    assert rc == 0 and resumed(out) == 0
    assert all(x3dtrace.read_metadata(tmp_path / f"f_{k}.png")["spp"] == 2 for k in range(3))

    rc, out, _ = run(*base, "--spp", 2, "--resume", "--size", "20x16")   # another size
    assert rc == 0 and resumed(out) == 0

    (tmp_path / "s.x3d").write_text((tmp_path / "s.x3d").read_text() + "<!-- edited -->\n")
    rc, out, _ = run(*base, "--spp", 2, "--resume", "--size", "20x16")   # another scene
    assert rc == 0 and resumed(out) == 0

    Image.new("RGB", (20, 16)).save(tmp_path / "f_0.png")           # no metadata at all
    rc, out, _ = run(*base, "--spp", 2, "--resume", "--size", "20x16")
    assert rc == 0 and resumed(out) == 2
    assert x3dtrace.read_metadata(tmp_path / "f_0.png")["spp"] == 2
