"""``x3dtrace compare A B``: figures, exit status by --tolerance, bad input.

Reference figures for a one-pixel change, from the definitions in
x3dtrace/metrics.py (levels are 8-bit; the mean is over pixels and channels;
PSNR = 10·log10(255²/MSE)): one channel of one pixel of a W×H image off by
k levels gives max k, mean k/(3WH), fraction over tolerance 1/(WH) when
tolerance < k, and MSE k²/(3WH).
"""

import json
import math

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal
from PIL import Image

import x3dtrace
from tests.conftest import COURSE, SCENES, requires_shared
from x3dtrace.cli import main
from x3dtrace.diagnostics import metrics
from x3dtrace.diagnostics.compare import compare_scene

W, H, K = 40, 30, 10


@pytest.fixture
def pair(tmp_path):
    """A rendered PNG and a copy with pixel (7, 5)'s green channel K levels higher."""
    image = x3dtrace.to_8bit(x3dtrace.load(SCENES / "demo.x3d").render(W, H))
    a, b = tmp_path / "a.png", tmp_path / "b.png"
    Image.fromarray(image).save(a)
    changed = image.copy()
    assert changed[5, 7, 1] <= 255 - K
    changed[5, 7, 1] += K
    Image.fromarray(changed).save(b)
    return a, b


def run(capsys, *argv):
    status = main(["compare", *map(str, argv)])
    out, err = capsys.readouterr()
    return status, out, err


def run_json(capsys, *argv):
    status, out, err = run(capsys, *argv, "--json")
    assert err == ""
    return status, json.loads(out)


def test_identical_images_pass(capsys, pair):
    a, _ = pair
    status, d = run_json(capsys, a, a, "--tolerance", "0")
    assert status == 0 and d["passed"] is True and d["exit_status"] == 0
    assert d["whole"]["max_abs"] == 0 and d["whole"]["fraction_over"] == 0
    assert d["whole"]["psnr"] is None                       # inf: identical


def test_one_pixel_off_figures(capsys, pair):
    a, b = pair
    status, d = run_json(capsys, a, b, "--tolerance", "0")
    assert status == 1 and d["passed"] is False
    e = d["whole"]
    assert e["pixels"] == W * H and e["max_abs"] == K and e["pixels_over"] == 1
    assert_allclose(e["mean_abs"], K / (3 * W * H), rtol=1e-12)
    assert_allclose(e["fraction_over"], 1 / (W * H), rtol=1e-12)
    assert_allclose(e["psnr"], 10 * math.log10(255 ** 2 / (K ** 2 / (3 * W * H))), rtol=1e-12)


@pytest.mark.parametrize("tolerance, max_fraction, status", [
    ("0", "0", 1), (str(K - 1), "0", 1), (str(K), "0", 0), ("255", "0", 0),
    ("0", str(1 / (W * H)), 0), ("0", str(0.5 / (W * H)), 1)])
def test_exit_status_follows_tolerance(capsys, pair, tolerance, max_fraction, status):
    a, b = pair
    got, out, _ = run(capsys, a, b, "--tolerance", tolerance, "--max-fraction", max_fraction)
    assert got == status
    assert out.strip().splitlines()[-1].startswith("PASS" if status == 0 else "FAIL")


def test_default_tolerance_is_2(capsys, tmp_path, pair):
    a, _ = pair
    image = np.asarray(Image.open(a)).copy()
    image[0, 0] = np.minimum(image[0, 0].astype(int) + 2, 255)
    Image.fromarray(image).save(tmp_path / "two.png")
    status, d = run_json(capsys, a, tmp_path / "two.png")
    assert d["tolerance"] == 2 and d["max_fraction"] == 0 and status == 0


def test_heat_map(capsys, tmp_path, pair):
    a, b = pair
    heat = tmp_path / "heat.png"
    status, _, _ = run(capsys, a, b, "--diff", heat)
    assert status == 1
    expected = metrics.diff_heatmap(np.asarray(Image.open(a)), np.asarray(Image.open(b)))
    with Image.open(heat) as im:
        assert_array_equal(np.asarray(im), expected)
    assert expected[5, 7].any() and not expected[0, 0].any()



def test_side_by_side(capsys, tmp_path, pair):
    """A | grey gap | B | grey gap | heat map, each panel the image's own pixels."""
    a, b = pair
    out = tmp_path / "sbs.png"
    status, text, _ = run(capsys, a, b, "--side-by-side", out)
    assert status == 1 and f"side by side (A | B | heat map): {out}" in text
    with Image.open(out) as im:
        assert im.format == "PNG" and im.size == (3 * W + 2 * 4, H)
        got = np.asarray(im.convert("RGB"))
    image_a, image_b = np.asarray(Image.open(a)), np.asarray(Image.open(b))
    assert_array_equal(got[:, :W], image_a)
    assert_array_equal(got[:, W + 4:2 * W + 4], image_b)
    assert (got[:, W:W + 4] == 128).all() and (got[:, 2 * W + 4:2 * W + 8] == 128).all()
    heat = got[:, 2 * W + 8:]
    assert heat[5, 7].any() and not heat[np.arange(H) != 5].any()      # only the changed pixel


def test_side_by_side_of_a_scene_shows_the_render(capsys, tmp_path):
    png, out = tmp_path / "cube.png", tmp_path / "sbs.png"
    image = x3dtrace.to_8bit(x3dtrace.load(SCENES / "cube.x3d").render(32, 24, spp=4))
    Image.fromarray(image).save(png)
    status, _, _ = run(capsys, SCENES / "cube.x3d", png, "--side-by-side", out, "-q")
    assert status == 0
    got = np.asarray(Image.open(out).convert("RGB"))
    assert_array_equal(got[:, :32], image)
    assert not got[:, 2 * 32 + 8:].any()                                # identical: no heat


def test_side_by_side_with_an_unknown_suffix_fails_before_rendering(capsys, tmp_path,
                                                                    monkeypatch):
    from x3dtrace.diagnostics import compare

    monkeypatch.setattr(compare, "compare_scene", lambda *a, **k: pytest.fail("rendered"))
    _, b = pair_images(tmp_path)
    status, out, err = run(capsys, SCENES / "cube.x3d", b, "--side-by-side", tmp_path / "s.xyz")
    assert status == 2 and out == "" and err.startswith("error: ") and err.count("\n") == 1


def pair_images(tmp_path):
    image = np.zeros((6, 8, 3), np.uint8)
    Image.fromarray(image).save(tmp_path / "p.png")
    return tmp_path / "p.png", tmp_path / "p.png"


# -- bad input: one line, exit 2 --------------------------------------------------------------
def one_line_error(capsys, *argv):
    status, out, err = run(capsys, *argv)
    assert status == 2 and out == ""
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), err
    return lines[0]


def test_missing_file(capsys, tmp_path, pair):
    a, _ = pair
    assert "no such image file" in one_line_error(capsys, a, tmp_path / "nope.png")
    assert "no such image file" in one_line_error(capsys, tmp_path / "nope.png", a)


def test_size_mismatch(capsys, tmp_path, pair):
    a, _ = pair
    Image.fromarray(np.zeros((H, W + 1, 3), np.uint8)).save(tmp_path / "wide.png")
    line = one_line_error(capsys, a, tmp_path / "wide.png")
    assert f"is {W}x{H}" in line and f"is {W + 1}x{H}" in line


def test_not_an_image(capsys, tmp_path, pair):
    a, _ = pair
    (tmp_path / "text.png").write_text("not a PNG")
    assert "cannot read the image" in one_line_error(capsys, a, tmp_path / "text.png")


def test_scene_must_come_first(capsys, pair):
    a, _ = pair
    assert "put the scene first" in one_line_error(capsys, a, SCENES / "cube.x3d")


def test_region_flat_needs_a_scene(capsys, pair):
    a, b = pair
    assert "needs a scene" in one_line_error(capsys, a, b, "--region", "flat")


def test_tolerance_out_of_range(pair):
    a, b = pair
    with pytest.raises(SystemExit) as exc:
        main(["compare", str(a), str(b), "--tolerance", "256"])
    assert exc.value.code == 2


# -- a scene against its own render, and against X_ITE ------------------------------------------
def test_scene_against_its_own_render(capsys, tmp_path):
    """The cube rendered at render's default spp (4) and saved is what `compare SCENE PNG`
    renders by default."""
    png = tmp_path / "cube.png"
    x3dtrace.save_png(x3dtrace.load(SCENES / "cube.x3d").render(32, 24, spp=4), png)
    status, d = run_json(capsys, SCENES / "cube.x3d", png, "--tolerance", "0")
    assert status == 0 and d["mode"] == "scene" and d["size"] == [32, 24]
    assert d["whole"]["max_abs"] == 0 and d["coverage_mismatch"] == 0


XITE_CUBE = ("iluminacao/cubo/cubo.x3d", "iluminacao/cubo/cubo.png")


@requires_shared
def test_scene_against_xite_matches_compare_scene(capsys):
    """The command's figures are tools/compare_refs.py's: compare_scene's, field by field."""
    scene, png = COURSE / "3D" / XITE_CUBE[0], COURSE / "xite" / XITE_CUBE[1]
    status, d = run_json(capsys, scene, png, "--straighten-horizon")
    ref = compare_scene(x3dtrace.load(scene), png, tolerance=2, straighten_horizon=True)
    for name in ("whole", "flat", "curved"):
        e = getattr(ref, name)
        got = d[name]
        assert (got["pixels"], got["max_abs"]) == (e.pixels, e.max_abs), name
        assert got["mean_abs"] == e.mean_abs and got["fraction_over"] == e.fraction_over, name
        assert got["psnr"] == (None if math.isinf(e.psnr) else e.psnr), name
    assert d["coverage_mismatch"] == ref.coverage_mismatch
    assert d["size"] == [320, 240]
    assert status == (0 if ref.whole.fraction_over == 0 else 1)


@requires_shared
def test_scene_against_xite_exit_status(capsys, tmp_path):
    """X_ITE's cube differs from x3dtrace's by at most a level or two (README,
    "Comparing with a browser"), so tolerance 0 fails where a big one passes;
    a copy of the PNG compared with itself passes at tolerance 0."""
    scene, png = COURSE / "3D" / XITE_CUBE[0], COURSE / "xite" / XITE_CUBE[1]
    ref = compare_scene(x3dtrace.load(scene), png, tolerance=0, straighten_horizon=True)
    assert ref.whole.max_abs > 0                     # the premise of this test
    assert run(capsys, scene, png, "--straighten-horizon", "--tolerance", "0")[0] == 1
    assert run(capsys, scene, png, "--straighten-horizon", "--tolerance", "64")[0] == 0
    assert run(capsys, png, png, "--tolerance", "0")[0] == 0
    image = np.asarray(Image.open(png).convert("RGB")).copy()
    image[120, 160] = 255 - image[120, 160]
    Image.fromarray(image).save(tmp_path / "changed.png")
    assert run(capsys, png, tmp_path / "changed.png", "--tolerance", "0")[0] == 1
    assert run(capsys, png, tmp_path / "changed.png", "--tolerance", "255")[0] == 0
