"""x3dtrace.testing: the assertions a course's grader would use.

Reference values: the seed cube's front-face centre (168, 168, 15), linear
(0.6574846, 0.6574846, 0.0574846), and the seed spline at t = 4 s, (0, 0, 0)
(../shared/seed/lighting-and-animation-review.md; see tests/unit/diagnostics/test_probe.py).
"""

import subprocess
import sys

import numpy as np
import pytest
from PIL import Image

import x3dtrace
from tests.conftest import SCENES, x3d
from x3dtrace.model.errors import X3DError
from x3dtrace.testing import as_scene, assert_field, assert_images_close, assert_pixel

CUBE = SCENES / "cube.x3d"
SPLINE = SCENES / "spline.x3d"
CENTRE, SIZE = (75, 50), (151, 101)


@pytest.mark.parametrize("scene", [CUBE, str(CUBE), "text", "Scene"])
def test_scene_forms(scene):
    if scene == "text":
        scene = CUBE.read_text()
    elif scene == "Scene":
        scene = x3dtrace.load(CUBE)
    assert_pixel(scene, CENTRE, (168, 168, 15), size=SIZE)
    assert isinstance(as_scene(scene), x3dtrace.Scene)


def test_8bit_and_linear_expectations():
    assert_pixel(CUBE, CENTRE, np.array([168, 168, 15], np.uint8), size=SIZE)
    assert_pixel(CUBE, CENTRE, (0.6574846, 0.6574846, 0.0574846), size=SIZE)
    with pytest.raises(AssertionError):
        assert_pixel(CUBE, CENTRE, (0.6575, 0.6575, 0.0575), size=SIZE)      # off by 1.5e-5
    assert_pixel(CUBE, CENTRE, (0.6575, 0.6575, 0.0575), atol=5e-5, size=SIZE)


def test_wrong_pixel_shows_the_terms():
    with pytest.raises(AssertionError) as exc:
        assert_pixel(CUBE, CENTRE, (168, 168, 16), size=SIZE)
    message = str(exc.value)
    assert "8-bit value (168, 168, 15), expected (168, 168, 16)" in message
    for term in ("N·L", "N·H", "diffuse", "specular", "(0.0574846, 0.0574846, 0.0574846)"):
        assert term in message
    assert_pixel(CUBE, CENTRE, (168, 168, 16), atol=1, size=SIZE)


def test_background_pixel():
    assert_pixel(CUBE, (0, 0), (0, 0, 0), size=SIZE)
    with pytest.raises(AssertionError, match="background"):
        assert_pixel(CUBE, (0, 0), (1, 0, 0), size=SIZE)


def test_expected_must_be_rgb():
    with pytest.raises(ValueError, match="three numbers"):
        assert_pixel(CUBE, CENTRE, (168, 168), size=SIZE)


def test_assert_field():
    assert_field(SPLINE, "esfera.translation", 4.0, (0, 0, 0))
    assert_field(SPLINE, "esfera.translation", 0.8, (-4.25, 0, 0))       # X3D-NOTES 6.2
    assert_field(SPLINE, "relogio.loop", 4.0, True)
    assert_field(SPLINE, "relogio.fraction_changed", 4.0, 0.5)
    assert_field(SPLINE, "esfera.children", 4.0, ["Shape"])
    with pytest.raises(AssertionError, match="esfera.translation at t = 4.8 s is 1 1 0"):
        assert_field(SPLINE, "esfera.translation", 4.8, (0, 0, 0))
    with pytest.raises(AssertionError):
        assert_field(SPLINE, "relogio.loop", 4.0, False)
    with pytest.raises(X3DError, match="esfera, move, relogio"):
        assert_field(SPLINE, "nada.translation", 4.0, (0, 0, 0))


def test_assert_field_no_event():
    body = ('<TimeSensor DEF="t" cycleInterval="2" startTime="10"/>'
            '<ScalarInterpolator DEF="s" key="0 1" keyValue="0 1"/>'
            '<ROUTE fromNode="t" fromField="fraction_changed" toNode="s" toField="set_fraction"/>')
    with pytest.raises(AssertionError, match="no event at t = 1 s"):
        assert_field(x3d(body), "s.value_changed", 1.0, 0.0)
    assert_field(x3d(body), "s.value_changed", 11.0, 0.5)


def test_assert_images_close(tmp_path):
    image = x3dtrace.load(SCENES / "demo.x3d").render(40, 30)
    eight = x3dtrace.to_8bit(image)
    png = tmp_path / "a.png"
    Image.fromarray(eight).save(png)
    errors = assert_images_close(png, image, tolerance=0)     # a path, linear floats
    assert errors.max_abs == 0 and errors.pixels == 1200
    changed = eight.copy()
    changed[3, 4, 0] = 255 - changed[3, 4, 0]
    heat = tmp_path / "heat.png"
    with pytest.raises(AssertionError, match=r"at pixel \(4, 3\)") as exc:
        assert_images_close(eight, changed, tolerance=2, diff=heat)
    assert "0.083 % of 1200 pixels" in str(exc.value) and heat.is_file()
    assert_images_close(eight, changed, tolerance=2, max_fraction=1 / 1200)
    with pytest.raises(AssertionError, match="image sizes differ: 40x30 vs 40x29"):
        assert_images_close(eight, eight[:-1])


def test_assert_render_matches_outside_pytest_resolves_against_the_callers_file(tmp_path):
    """No pytest run: relative paths are the calling script's, not the working folder's;
    update=True writes the reference, then the same call compares and passes."""
    folder = tmp_path / "project"
    folder.mkdir()
    (folder / "check.py").write_text(
        "from x3dtrace.testing import assert_render_matches\n"
        f"assert_render_matches({str(CUBE)!r}, 'refs/cube.png', size=(16, 12), update=True)\n"
        f"errors = assert_render_matches({str(CUBE)!r}, 'refs/cube.png')\n"
        "print(errors.max_abs, errors.pixels)\n")
    out = subprocess.run([sys.executable, str(folder / "check.py")], cwd=tmp_path,
                         capture_output=True, text=True, timeout=120, check=False)
    assert out.returncode == 0, out.stderr[-2000:]
    assert out.stdout.split() == ["0", "192"]
    written = np.asarray(Image.open(folder / "refs" / "cube.png").convert("RGB"))
    rendered = x3dtrace.load(CUBE).render(16, 12)
    assert np.array_equal(written, np.rint(np.clip(rendered, 0, 1) * 255).astype(np.uint8))
    assert not (tmp_path / "refs").exists()
