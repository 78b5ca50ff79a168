"""``compare`` inputs from strangers and the files compare and probe write (issue #17
items 3 and 6): an input image is sized from its header before it is decoded (a PNG
claiming 2.5 gigapixels is one line, exit 2, in milliseconds), and no output — compare's
heat map and side-by-side, a pass's picture and values — may be the scene, a file it
reads, or an input image; the file is left as it was.
"""

import time

import numpy as np
import pytest
from PIL import Image

import x3dtrace.scene
from tests.conftest import png_header_only, x3d
from x3dtrace import X3DError
from x3dtrace.cli import main
from x3dtrace.diagnostics import compare as diagnostics_compare


@pytest.fixture
def files(tmp_path):
    """scene.x3d reading wall.png; a.png, the render-sized image; bomb.png, 50000² declared."""
    Image.new("RGB", (4, 4), (90, 20, 200)).save(tmp_path / "wall.png")
    (tmp_path / "scene.x3d").write_text(x3d(
        '<Viewpoint position="0 0 4"/><Shape><Appearance><Material/>'
        '<ImageTexture url=\'"wall.png"\'/></Appearance><Box/></Shape>'))
    Image.fromarray(np.full((6, 8, 3), 40, np.uint8)).save(tmp_path / "a.png")
    (tmp_path / "bomb.png").write_bytes(png_header_only(50_000, 50_000))
    return tmp_path


def run(capsys, *argv):
    start = time.perf_counter()
    status = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    assert "Traceback" not in err
    return status, out, err, time.perf_counter() - start


def one_line(capsys, *argv):
    status, out, err, seconds = run(capsys, *argv)
    assert (status, out) == (2, ""), err
    lines = err.splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), err
    return lines[0], seconds


@pytest.fixture
def no_decoding(monkeypatch):
    """Decoding an image (load_png) or reading a scene fails loudly."""
    def fail(*args, **kwargs):
        raise AssertionError("decoded or loaded")

    monkeypatch.setattr(diagnostics_compare, "load_png", fail)
    monkeypatch.setattr(x3dtrace.scene, "load", fail)


# -- inputs: the header decides -------------------------------------------------------------------
@pytest.mark.parametrize("order", ["as B", "as A"])
def test_a_png_claiming_gigapixels_is_one_line_before_decoding(capsys, files, no_decoding,
                                                               order):
    a, bomb = files / "a.png", files / "bomb.png"
    argv = (a, bomb) if order == "as B" else (bomb, a)
    line, seconds = one_line(capsys, "compare", *argv)
    assert line == (f"error: {bomb}: the image bomb.png declares 2500000000 pixels (a "
                    "decompression bomb?), over the limit of 178956970 texels")
    assert seconds < 1


def test_a_huge_reference_for_a_scene_is_refused_before_the_scene_is_read(capsys, files,
                                                                         no_decoding):
    line, _ = one_line(capsys, "compare", files / "scene.x3d", files / "bomb.png")
    assert "bomb.png declares 2500000000 pixels" in line


def test_an_image_within_the_pixel_limit_but_over_the_budget_is_refused_before_decoding(
        capsys, files, no_decoding):
    """12000² = 144 M pixels: within the input limit, and 23 GB to compare."""
    (files / "big.png").write_bytes(png_header_only(12_000, 12_000))
    line, seconds = one_line(capsys, "compare", files / "big.png", files / "big.png")
    assert line.startswith("error: comparing 12000x12000 images would take 21.5 GiB")
    assert seconds < 1


def test_the_input_limit_is_what_pillow_decodes(capsys, files, no_decoding):
    """15000² = 225 M pixels: within MAX_PIXELS, beyond what pillow decodes (twice its
    MAX_IMAGE_PIXELS, 178,956,970): refused with that figure, never decoded."""
    from PIL import Image

    assert diagnostics_compare.max_input_pixels() == 2 * Image.MAX_IMAGE_PIXELS == 178956970
    (files / "big.png").write_bytes(png_header_only(15_000, 15_000))
    line, _ = one_line(capsys, "compare", files / "a.png", files / "big.png")
    assert line.endswith("the image big.png declares 225000000 pixels (a decompression "
                         "bomb?), over the limit of 178956970 texels")


def test_the_api_checks_the_header_too(files, no_decoding):
    with pytest.raises(X3DError, match="declares 2500000000 pixels"):
        diagnostics_compare.compare_png_files(files / "a.png", files / "bomb.png")
    with pytest.raises(X3DError, match="declares 2500000000 pixels"):
        diagnostics_compare.load_image(files / "bomb.png")


def test_comparing_images_counts_against_the_memory_budget(capsys, files):
    Image.fromarray(np.zeros((600, 800, 3), np.uint8)).save(files / "big.png")
    # 480,000 pixels × 160 bytes (two 8-bit images, differences, masks, a heat map) = 73 MB.
    line, _ = one_line(capsys, "compare", files / "big.png", files / "big.png",
                       "--max-memory", "16M")
    assert line.startswith("error: comparing 800x600 images would take 73.2 MiB")


# -- outputs: never the scene, a file it reads, or an input ---------------------------------------
def unchanged(paths):
    before = {p: p.read_bytes() for p in paths}
    return lambda: all(p.read_bytes() == data for p, data in before.items())


@pytest.mark.parametrize("flag", ["--diff", "--side-by-side"])
@pytest.mark.parametrize("target", ["wall.png", "a.png"])
def test_compare_never_writes_over_the_scene_s_files_or_its_reference(capsys, files, flag,
                                                                      target):
    same = unchanged([files / "scene.x3d", files / "wall.png", files / "a.png"])
    line, _ = one_line(capsys, "compare", files / "scene.x3d", files / "a.png", flag,
                       files / target)
    assert line.startswith(f"error: cannot write {files / target}: it is ")
    assert "a file the scene reads (x3dtrace never overwrites its input)" in line
    assert same()


@pytest.mark.parametrize("flag", ["--diff", "--side-by-side"])
def test_compare_of_two_images_never_writes_over_either(capsys, files, flag):
    Image.fromarray(np.full((6, 8, 3), 41, np.uint8)).save(files / "b.png")
    same = unchanged([files / "a.png", files / "b.png"])
    for target in ("a.png", "b.png"):
        line, _ = one_line(capsys, "compare", files / "a.png", files / "b.png", flag,
                           files / target)
        assert line.startswith(f"error: cannot write {files / target}: it is ")
    assert same()


def test_compare_writes_a_heat_map_elsewhere(capsys, files):
    status, _, err, _ = run(capsys, "compare", files / "scene.x3d", files / "a.png",
                            "--diff", files / "heat.png", "--max-fraction", "1")
    assert status == 0, err
    with Image.open(files / "heat.png") as heat:
        assert heat.size == (8, 6)


@pytest.mark.parametrize("target", ["scene.x3d", "wall.png"])
def test_a_pass_is_never_written_over_the_scene_or_its_texture(capsys, files, target):
    """``-o scene.x3d``: the picture would replace the scene; ``-o wall.png`` the texture
    it reads.  Neither is touched, and no companion .npy is written either."""
    same = unchanged([files / "scene.x3d", files / "wall.png"])
    line, _ = one_line(capsys, "probe", files / "scene.x3d", "--pass", "depth", "--size",
                       "8x6", "-o", files / target)
    assert line.startswith(f"error: cannot write {files / target}: it is ")
    assert same()
    assert not (files / "scene.npy").exists() and not (files / "wall.npy").exists()


def test_a_pass_next_to_the_scene_is_written(capsys, files):
    status, _, err, _ = run(capsys, "probe", files / "scene.x3d", "--pass", "depth", "--size",
                            "8x6", "-o", files / "scene_depth.png", "-q")
    assert status == 0, err
    assert np.load(files / "scene_depth.npy").shape == (6, 8)


def test_a_pass_over_the_memory_budget_is_one_line(capsys, files):
    line, _ = one_line(capsys, "probe", files / "scene.x3d", "--pass", "normal", "--size",
                       "800x600", "-o", files / "n.png", "--max-memory", "64M")
    assert line.startswith("error: the normal pass of a 800x600 image (its planes and rays) "
                           "would take")
    assert not (files / "n.png").exists()
