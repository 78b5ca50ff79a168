"""``x3dtrace render A.x3d B.x3d … [-o 'out/{stem}.png']`` and
:func:`x3dtrace.render_many` (issue #13 item 3): many scenes in one process, one error
line per failed scene while the others still render, exit status 2 if any failed, and
output names checked before anything renders.

Expected file names are spelt out by hand from the rules ({stem}: the file name
without its suffix, {name}: with it, {index}: the position from 0); expected pixels
come from rendering the scene alone with :meth:`x3dtrace.Scene.render`.
"""

import shutil
from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_array_equal
from PIL import Image

import x3dtrace
from tests.conftest import SCENES, x3d
from x3dtrace.output import stills

SIZE = ["--size", "16x12", "--spp", "1", "--threads", "1"]


@pytest.fixture
def scenes(tmp_path):
    """good.x3d (the cube), bad.x3d (a malformed field), a missing nope.x3d, and the cube
    again as a/cube.x3d and b/cube.x3d."""
    shutil.copy(SCENES / "cube.x3d", tmp_path / "good.x3d")
    (tmp_path / "bad.x3d").write_text(x3d('<Shape><Box size="1 2"/></Shape>'))
    for folder in ("a", "b"):
        (tmp_path / folder).mkdir()
        shutil.copy(SCENES / "cube.x3d", tmp_path / folder / "cube.x3d")
    return tmp_path


def pixels(path) -> np.ndarray:
    with Image.open(path) as im:
        return np.asarray(im.convert("RGB"))


def alone(scene) -> np.ndarray:
    """The scene rendered by itself, as the PNG's 8-bit values."""
    return x3dtrace.to_8bit(x3dtrace.load(scene).render(16, 12, spp=1))


def pngs(folder) -> list[str]:
    return sorted(str(p.relative_to(folder)) for p in folder.rglob("*.png"))


# -- a failing scene does not stop the others ------------------------------------------------------
def test_missing_bad_and_good_give_one_image_two_error_lines_and_status_2(run, scenes):
    rc, out, err = run("render", "nope.x3d", "bad.x3d", "good.x3d", "-o", "out/{stem}.png",
                       *SIZE)
    assert rc == 2
    assert pngs(scenes) == ["out/good.png"]                 # exactly one image, anywhere
    lines = err.splitlines()
    assert len(lines) == 2, err
    assert lines[0].startswith("error: nope.x3d: ") and "No such file" in lines[0]
    assert lines[1].startswith("error: ") and "bad.x3d:1: Box.size: bad SFVec3f" in lines[1]
    assert "Traceback" not in err
    (line,) = out.splitlines()                              # today's success line, once
    assert line.startswith("out/good.png: 16x12, spp 1, t = 0 s, 12 triangles, ")
    assert_array_equal(pixels(scenes / "out" / "good.png"), alone(scenes / "good.x3d"))


def test_failures_in_any_position(run, scenes):
    rc, out, err = run("render", "good.x3d", "nope.x3d", "a/cube.x3d", "-o", "{stem}.png",
                       *SIZE)
    assert rc == 2 and pngs(scenes) == ["cube.png", "good.png"]
    assert len(err.splitlines()) == 1 and len(out.splitlines()) == 2


def test_all_good_is_status_0(run, scenes):
    rc, out, err = run("render", "good.x3d", "a/cube.x3d", *SIZE)
    assert (rc, err) == (0, "")
    assert pngs(scenes) == ["cube.png", "good.png"]         # default: own name, .png, here
    assert [ln.split(":")[0] for ln in out.splitlines()] == ["good.png", "cube.png"]


def test_a_scene_renders_the_same_in_a_batch_as_alone(run, scenes):
    """Scenes share the process (kernels, imports), never state: the second of a batch is
    byte for byte the scene rendered by itself."""
    assert run("render", "good.x3d", SCENES / "demo.x3d", "-o", "batch/{stem}.png", *SIZE)[0] == 0
    assert run("render", SCENES / "demo.x3d", "-o", "one.png", *SIZE)[0] == 0
    assert (scenes / "batch" / "demo.png").read_bytes() == (scenes / "one.png").read_bytes()
    assert_array_equal(pixels(scenes / "one.png"), alone(SCENES / "demo.x3d"))


# -- output names ----------------------------------------------------------------------------------
def test_placeholders_expand(run, scenes):
    rc, _, err = run("render", "good.x3d", "a/cube.x3d", "-o", "o/{index:02d}-{name}-{stem}.png",
                       *SIZE)
    assert (rc, err) == (0, "")
    assert pngs(scenes) == ["o/00-good.x3d-good.png", "o/01-cube.x3d-cube.png"]


def test_same_stem_in_two_folders_is_refused_before_rendering(run, scenes, monkeypatch):
    rendered = []
    monkeypatch.setattr(x3dtrace.Scene, "render_result",
                        lambda self, *a, **k: rendered.append(self) or pytest.fail("rendered"))
    for argv in (["-o", "out/{stem}.png"], []):            # a pattern, and the default names
        rc, out, err = run("render", "good.x3d", "a/cube.x3d", "b/cube.x3d", *argv, *SIZE)
        assert rc == 2 and out == ""
        (line,) = err.splitlines()
        assert line.startswith("error: a/cube.x3d and b/cube.x3d would both be written to ")
        assert "{index}" in line                            # how to tell them apart
    assert rendered == [] and pngs(scenes) == []


def test_index_tells_same_stems_apart(run, scenes):
    rc, _, err = run("render", "a/cube.x3d", "b/cube.x3d", "-o", "out/{stem}_{index}.png", *SIZE)
    assert (rc, err) == (0, "")
    assert pngs(scenes) == ["out/cube_0.png", "out/cube_1.png"]


def test_one_output_for_several_scenes_is_refused(run, scenes):
    rc, out, err = run("render", "good.x3d", "a/cube.x3d", "-o", "out.png", *SIZE)
    assert rc == 2 and out == "" and pngs(scenes) == []
    (line,) = err.splitlines()
    assert line.startswith("error: -o out.png names one file for 2 scenes")


@pytest.mark.parametrize("name, message", [
    ("picture.image", ".image is not an image format x3dtrace writes (use one of .exr, "),
    ("picture", "no file suffix to say the image format"),
])
def test_an_output_name_without_a_format_is_one_line_before_rendering(run, scenes, name,
                                                                       message):
    before = sorted(p.name for p in scenes.rglob("*"))
    rc, out, err = run("render", "good.x3d", "-o", name, *SIZE)
    assert rc == 2 and out == ""
    (line,) = err.splitlines()
    assert line == f"error: cannot write {name}: {message}" or \
        line.startswith(f"error: cannot write {name}: {message}"), line
    assert sorted(p.name for p in scenes.rglob("*")) == before       # nothing written


@pytest.mark.parametrize("pattern, message", [
    ("out/{stem.png", "expected '}' before end of string"),
    ("out/{file}.png", "unknown placeholder {file}"),
    ("out/{}.png", "unknown placeholder {}"),
    ("out/{stem:03d}.png", "output pattern"),                 # a spec that does not fit
])
def test_bad_patterns_are_one_line_before_rendering(run, scenes, pattern, message):
    rc, out, err = run("render", "good.x3d", "a/cube.x3d", "-o", pattern, *SIZE)
    assert rc == 2 and out == "" and pngs(scenes) == []
    (line,) = err.splitlines()
    assert line.startswith("error: ") and message in line


def test_an_output_over_a_scene_is_refused(run, scenes):
    rc, _, err = run("render", "good.x3d", "-o", "{name}", *SIZE)
    assert rc == 2 and "would be written over the scene" in err
    assert (scenes / "good.x3d").read_bytes() == (SCENES / "cube.x3d").read_bytes()


def test_a_bad_size_is_one_line_not_one_per_scene(run, scenes):
    rc, _, err = run("render", "good.x3d", "a/cube.x3d", "--size", "0x10")
    assert rc == 2 and len(err.splitlines()) == 1 and "image size 0x10 is out of range" in err


# -- render passes of several scenes ---------------------------------------------------------------
def test_passes_of_several_scenes(run, scenes):
    rc, out, err = run("render", "good.x3d", "nope.x3d", "a/cube.x3d", "--pass", "depth", *SIZE)
    assert rc == 2 and len(err.splitlines()) == 1 and "nope.x3d" in err
    assert pngs(scenes) == ["cube_depth.png", "good_depth.png"]
    assert out.split() == ["good_depth.png", "good_depth.npy", "cube_depth.png",
                           "cube_depth.npy"]
    depth = np.load(scenes / "cube_depth.npy")
    assert depth.shape == (12, 16) and np.isfinite(depth).any()


# -- the Python API --------------------------------------------------------------------------------
def test_render_many_returns_one_result_per_scene_in_order(scenes, monkeypatch):
    monkeypatch.chdir(scenes)
    seen = []
    results = x3dtrace.render_many(["good.x3d", "nope.x3d", scenes / "bad.x3d"],
                                   "out/{index}_{stem}.png", 16, 12, threads=1,
                                   on_result=seen.append)
    assert seen == results
    assert [r.ok for r in results] == [True, False, False]
    good, missing, bad = results
    assert good.output == good.files[0] == Path("out/0_good.png")
    assert good.triangles == 12 and good.seconds > 0 and good.error is None
    assert missing.output is None and missing.error.startswith("nope.x3d: ")
    assert bad.error.startswith(f"{scenes / 'bad.x3d'}:1: Box.size")   # names it, once
    assert "\n" not in missing.error + bad.error
    assert pngs(scenes) == ["out/0_good.png"]
    assert_array_equal(pixels(scenes / "out" / "0_good.png"), alone(scenes / "good.x3d"))


def test_render_many_checks_names_before_any_scene_loads(scenes, monkeypatch):
    monkeypatch.setattr(x3dtrace.scene, "load", lambda *a, **k: pytest.fail("loaded"))
    with pytest.raises(x3dtrace.X3DError, match="would both be written to"):
        x3dtrace.render_many([scenes / "a" / "cube.x3d", scenes / "b" / "cube.x3d"],
                             scenes / "{stem}.png")


def test_scene_error_prefixes_the_scene_unless_the_message_starts_with_it(tmp_path):
    scene = tmp_path / "s.x3d"
    own = x3dtrace.X3DError("bad", x3dtrace.FileLoc(str(scene), 3), "Box", "size")
    assert stills.scene_error(scene, own) == f"{scene}:3: Box.size: bad"
    inner = x3dtrace.X3DError("bad", x3dtrace.FileLoc(str(tmp_path / "inner.x3d"), 2))
    assert stills.scene_error(scene, inner) == f"{scene}: {tmp_path / 'inner.x3d'}:2: bad"
    longer = x3dtrace.X3DError("bad", x3dtrace.FileLoc(str(scene) + "v", 1))   # s.x3dv
    assert stills.scene_error(scene, longer).startswith(f"{scene}: {scene}v:1")
    assert stills.scene_error(scene, OSError(28, "No space left on device", "o.png")) == \
        f"{scene}: o.png: No space left on device"
    assert stills.scene_error(scene, x3dtrace.X3DError("two\nlines")) == f"{scene}: two lines"
