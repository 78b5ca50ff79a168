"""The pytest plugin (x3dtrace/pytest_plugin.py, issue #15 item 8), run as a user runs
it: each case writes a small test project with ``pytester`` and runs pytest on it.

References are made here, independently of the plugin: the cube rendered at 16x12
by :meth:`Scene.render` and quantised as round(clamp(I)·255) with numpy, saved with
PIL.  The runs are in-process; the renderer and PIL's PNG codec are imported by this
module first (a module first imported inside a pytester run is dropped from
sys.modules after it, and would then be imported a second time).
"""

import json
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

import x3dtrace
import x3dtrace.pytest_plugin
import x3dtrace.testing
from tests.conftest import ROOT, SCENES

pytest_plugins = ["pytester"]

CUBE = SCENES / "cube.x3d"
W, H = 16, 12
EXAMPLE = ROOT / "docs" / "example_project"


def quantise(image: np.ndarray) -> np.ndarray:
    return np.rint(np.clip(image, 0.0, 1.0) * 255.0).astype(np.uint8)


@pytest.fixture(scope="module", autouse=True)
def imported_here(tmp_path_factory):
    """What the runs below use, imported out here: a render with Text (fontTools,
    mapbox_earcut), a reference written, compared and failed (PIL's PNG codec, the heat
    map)."""
    folder = tmp_path_factory.mktemp("warm")
    scene = x3dtrace.load(EXAMPLE / "scenes" / "toy.x3d")
    save(folder / "toy.png", quantise(scene.render(8, 6)))
    x3dtrace.testing.assert_render_matches(scene, folder / "toy.png", update=False)
    with pytest.raises(AssertionError):
        x3dtrace.testing.assert_render_matches(scene, folder / "toy.png", time=0.5,
                                               update=False)


@pytest.fixture(scope="module")
def cube8() -> np.ndarray:
    """(12, 16, 3) uint8: the cube as a PNG holds it."""
    return quantise(x3dtrace.load(CUBE).render(W, H))


def save(path: Path, image: np.ndarray) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    Image.fromarray(image).save(path)


def run(pytester, *args):
    """pytest in-process on pytester's folder.  x3dtrace is imported already, so the inner
    run's assertion rewriter cannot take it and says so: silenced.  Hypothesis's plugin
    (0.65 s a run) is not needed there."""
    return pytester.runpytest("-p", "no:hypothesispytest", "-W",
                              "ignore::pytest.PytestAssertRewriteWarning", *args)


def read(path: Path) -> np.ndarray:
    with Image.open(path) as im:
        return np.asarray(im.convert("RGB"))


TEST_CUBE = f"""
from x3dtrace.testing import assert_render_matches

CUBE = {str(CUBE)!r}


def test_cube():
    assert_render_matches(CUBE, "refs/cube.png", size=({W}, {H}))
"""


# -- registration -----------------------------------------------------------------------------
def test_the_entry_point_loads_the_plugin_in_every_run(request, pytester):
    assert request.config.pluginmanager.get_plugin("x3dtrace") is x3dtrace.pytest_plugin
    result = run(pytester, "--help")
    result.stdout.fnmatch_lines(["*x3dtrace reference renders*", "*--x3d-update-refs*",
                                 "*--x3d-results=DIR*"])


def test_the_plugin_imports_nothing_heavy():
    """pytest imports it in every run of any project: no numpy, PIL, renderer."""
    code = ("import sys, json, x3dtrace.pytest_plugin; "
            "print(json.dumps(sorted(sys.modules)))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True, cwd=ROOT, timeout=60).stdout
    modules = set(json.loads(out))
    heavy = [m for m in modules if m.split(".")[0] in ("numpy", "PIL", "lxml", "numba",
                                                      "embreex", "quickjs", "fontTools")]
    ours = sorted(m for m in modules if m.startswith("x3dtrace"))
    assert heavy == []
    assert set(ours) <= {"x3dtrace", "x3dtrace._version", "x3dtrace.model",
                         "x3dtrace.model.errors", "x3dtrace.pytest_plugin"}, ours


# -- comparing ------------------------------------------------------------------------------
def test_a_matching_render_passes(pytester, cube8):
    save(pytester.path / "refs" / "cube.png", cube8)
    pytester.makepyfile(test_cube=TEST_CUBE)
    result = run(pytester)
    result.assert_outcomes(passed=1)
    assert "x3dtrace reference images" not in result.stdout.str()


def test_a_mismatch_shows_the_users_line_and_the_pixel_report(pytester, cube8):
    reference = cube8.copy()
    x, y = W // 2, H // 2                         # on the front face
    reference[y, x, 0] -= 40
    save(pytester.path / "refs" / "cube.png", reference)
    pytester.makepyfile(test_cube=TEST_CUBE)
    results = pytester.path / "results"
    result = run(pytester, f"--x3d-results={results}")
    result.assert_outcomes(failed=1)
    render_png = results / "test_cube.py_test_cube-cube.png"
    heat_png = results / "test_cube.py_test_cube-cube-diff.png"
    result.stdout.fnmatch_lines([
        "    def test_cube():",
        f">       assert_render_matches(CUBE, \"refs/cube.png\", size=({W}, {H}))",
        ("E       AssertionError: the render of */cube.x3d (16x12, spp 1, t = 0 s) does not "
         "match refs/cube.png:"),
        (f"E         {100 / (W * H):.3f} % of {W * H} pixels differ by more than 2 levels "
         f"(allowed 0 %); max 40 levels at pixel ({x}, {y}): render "
         f"{tuple(cube8[y, x].tolist())} vs reference {tuple(reference[y, x].tolist())}; *"),
        f"E         render:   {render_png}",
        f"E         heat map: {heat_png}",
        ("E         if the render is right, run pytest --x3d-update-refs to make it the "
         "reference"),
        "",
        "test_cube.py:7: AssertionError",
    ])
    out = result.stdout.str()
    for helper in ("__tracebackhide__", "def assert_render_matches", "x3dtrace/testing.py",
                   "_plugin_session", "raise AssertionError"):
        assert helper not in out
    assert np.array_equal(read(render_png), cube8)        # the failing render, as rendered
    heat = read(heat_png)
    assert heat.shape == (H, W, 3)
    assert np.count_nonzero(heat.any(axis=-1)) == 1 and heat[y, x].any()   # one hot pixel


@pytest.mark.parametrize("case, message", [
    ("size", "reference refs/cube.png is 16x12, the render of * is 8x6: drop size= *"),
    ("missing", ("no reference image refs/cube.png (*refs/cube.png) for *cube.x3d; run pytest "
                 "--x3d-update-refs to write it")),
    ("no size", ("no reference image refs/cube.png (*); run pytest --x3d-update-refs to write "
                 "it (pass size=(width, height) the first time)")),
])
def test_size_and_missing_references_are_assertion_errors(pytester, cube8, case, message):
    if case == "size":
        save(pytester.path / "refs" / "cube.png", cube8)
    size = {"size": ", size=(8, 6)", "missing": f", size=({W}, {H})", "no size": ""}[case]
    pytester.makepyfile(test_cube=f"""
from x3dtrace.testing import assert_render_matches

def test_cube():
    assert_render_matches({str(CUBE)!r}, "refs/cube.png"{size})
""")
    result = run(pytester)
    result.assert_outcomes(failed=1)
    result.stdout.fnmatch_lines([f"E       AssertionError: {message}"])
    assert "X3DError" not in result.stdout.str()


def test_max_fraction_allows_some_pixels(tmp_path, cube8):
    reference = cube8.copy()
    reference[0, :4] = 255                         # 4 of 192 pixels far off
    save(tmp_path / "ref.png", reference)
    with pytest.raises(AssertionError, match=r"2\.083 % of 192 pixels"):
        x3dtrace.testing.assert_render_matches(CUBE, tmp_path / "ref.png", update=False)
    errors = x3dtrace.testing.assert_render_matches(CUBE, tmp_path / "ref.png",
                                                    max_fraction=4 / 192, update=False)
    assert errors.max_abs == 255 and errors.pixels == 192


@pytest.mark.parametrize("call, report", [
    (f"assert_pixel(CUBE, (8, 6), (0, 0, 0), size=({W}, {H}))",
      "E  *pixel (8, 6) of 16x12 at t = 0 s: 8-bit value (*), expected (0, 0, 0) (atol 0)*"),
    ('assert_field(SPLINE, "esfera.translation", 4.8, (0, 0, 0))',
     "E  *esfera.translation at t = 4.8 s is 1 1 0, expected (0, 0, 0)"),
    ("assert_images_close(np.zeros((2, 3, 3), np.uint8), np.zeros((3, 3, 3), np.uint8))",
      "E       AssertionError: image sizes differ: 3x2 vs 3x3"),
])
def test_every_helper_hides_its_own_frames(pytester, call, report):
    pytester.makepyfile(test_helper=f"""
import numpy as np
from x3dtrace.testing import assert_field, assert_images_close, assert_pixel

CUBE, SPLINE = {str(CUBE)!r}, {str(SCENES / "spline.x3d")!r}


def test_helper():
    {call}
""")
    result = run(pytester)
    result.assert_outcomes(failed=1)
    result.stdout.fnmatch_lines(["    def test_helper():", f">       {call}", report])
    out = result.stdout.str()
    assert "__tracebackhide__" not in out and "x3dtrace/testing.py" not in out


# -- regenerating -----------------------------------------------------------------------------
def test_update_refs_writes_then_keeps_the_references(pytester, cube8):
    pytester.makepyfile(test_cube=TEST_CUBE)
    ref = pytester.path / "refs" / "cube.png"

    first = run(pytester, "--x3d-update-refs")
    first.assert_outcomes(passed=1)
    first.stdout.fnmatch_lines([
        ("x3dtrace: --x3d-update-refs: reference images are written from the renders, not "
         "compared"),
        "*x3dtrace reference images*",
        "written:   refs/cube.png",
        "x3dtrace: 1 reference image(s) written, 0 unchanged",
    ])
    assert np.array_equal(read(ref), cube8)

    run(pytester).assert_outcomes(passed=1)       # and now it compares, and matches

    stamp = ref.stat().st_mtime_ns
    again = run(pytester, "--x3d-update-refs")      # same pixels: file left alone
    again.assert_outcomes(passed=1)
    again.stdout.fnmatch_lines(["x3dtrace: 0 reference image(s) written, 1 unchanged"])
    assert ref.stat().st_mtime_ns == stamp

    save(ref, np.zeros((6, 8, 3), np.uint8))             # a stale reference of another size
    run(pytester).assert_outcomes(failed=1)
    run(pytester, "--x3d-update-refs").assert_outcomes(passed=1)
    assert np.array_equal(read(ref), cube8)


# -- fixtures ---------------------------------------------------------------------------------
def test_fixtures_load_and_render_relative_to_the_test_file(pytester, cube8):
    folder = pytester.path / "sub"
    folder.mkdir()
    shutil.copy(CUBE, folder / "cube.x3d")
    (folder / "test_fixtures.py").write_text(f"""
import numpy as np
import x3dtrace

def test_scene(x3d_scene, x3d_render, x3d_update_refs):
    scene = x3d_scene("cube.x3d")                       # beside this file, not the cwd
    assert isinstance(scene, x3dtrace.Scene)
    image = x3d_render(scene, size=({W}, {H}))
    assert image.shape == ({H}, {W}, 3) and image.dtype == np.float32
    assert np.array_equal(x3d_render("cube.x3d", size=({W}, {H})), image)
    text = x3d_scene({CUBE.read_text()!r})                # X3D text
    assert np.array_equal(x3d_render(text, size=({W}, {H})), image)
    assert x3d_update_refs is False
    np.save("image.npy", image)
""")
    result = run(pytester, "sub")                   # the cwd is not the test's folder
    result.assert_outcomes(passed=1)
    assert np.array_equal(quantise(np.load(pytester.path / "image.npy")), cube8)


# -- the sample project in docs/ --------------------------------------------------------------
def copy_example(pytester) -> Path:
    shutil.copytree(EXAMPLE, pytester.path, dirs_exist_ok=True,
                    ignore=shutil.ignore_patterns("__pycache__", ".pytest_cache"))
    return pytester.path


def test_the_example_project_passes(pytester):
    copy_example(pytester)
    result = run(pytester)
    result.assert_outcomes(passed=3)


def test_the_example_project_fails_on_a_changed_scene_and_regenerates(pytester):
    root = copy_example(pytester)
    scene = root / "scenes" / "toy.x3d"
    scene.write_text(scene.read_text().replace('diffuseColor="0.9 0.3 0.2"',
                                               'diffuseColor="0.9 0.3 0.6"'))
    refs = {p.name: read(p) for p in (root / "tests" / "refs").glob("*.png")}
    assert sorted(refs) == ["front-0.5s.png", "front.png"]

    failed = run(pytester)
    failed.assert_outcomes(passed=1, failed=2)
    failed.stdout.fnmatch_lines([
        '>       assert_render_matches(SCENE, "refs/front.png", size=(64, 48))',
        ("E       AssertionError: the render of ../scenes/toy.x3d (64x48, spp 1, t = 0 s) does "
         "not match refs/front.png:"),
        ("E         * % of 3072 pixels differ by more than 2 levels (allowed 0 %); max * levels "
         "at pixel (*): render (*) vs reference (*); mean *, PSNR * dB"),
        "tests/test_toy.py:15: AssertionError",
    ])
    assert "def assert_render_matches" not in failed.stdout.str()

    updated = run(pytester, "--x3d-update-refs")
    updated.assert_outcomes(passed=3)
    updated.stdout.fnmatch_lines(["written:   tests/refs/front.png",
                                  "written:   tests/refs/front-0.5s.png",
                                  "x3dtrace: 2 reference image(s) written, 0 unchanged"])
    for name, old in refs.items():
        new = read(root / "tests" / "refs" / name)
        changed = np.any(new != old, axis=-1)
        assert 0 < changed.mean() < 0.5, name            # the box's pixels, not the rest
        assert np.all(new[changed][:, 2] > old[changed][:, 2])    # more blue, as edited
    run(pytester).assert_outcomes(passed=3)
