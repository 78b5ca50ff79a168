"""Values at the edges on the command line (issue #17 item 5): a non-finite --time, a
huge --size, --spp, --threads, --tessellation or --repeats, a 5,000-digit number — refused
before any scene is read, with one error line and exit status 2, by every command that
takes the option (render's and animate's own --time are declared in their modules).

Parse errors are argparse's (its usage, then one ``x3dtrace CMD: error: argument …``
line); range errors of the scene options are one ``error: …`` line from the command, before
it loads the scene.
"""

import numpy as np
import pytest
from PIL import Image

import x3dtrace.scene
from tests.conftest import SCENES
from x3dtrace import options as render_options
from x3dtrace.cli import main
from x3dtrace.geometry import tessellate

CUBE = str(SCENES / "cube.x3d")


@pytest.fixture
def reference(tmp_path):
    path = tmp_path / "ref.png"
    Image.fromarray(np.zeros((6, 8, 3), np.uint8)).save(path)
    return str(path)


@pytest.fixture
def no_load(monkeypatch):
    """Make reading any scene fail loudly: the refusals must come before it."""
    def load(*args, **kwargs):
        raise AssertionError("the scene was read")

    monkeypatch.setattr(x3dtrace.scene, "load", load)


#: Each command that takes --time, as the least argv that renders (compare: a scene as A).
TIMED = {
    "probe": lambda ref: ["probe", CUBE, "--pixel", "0", "0"],
    "compare": lambda ref: ["compare", CUBE, ref],
    "bench": lambda ref: ["bench", CUBE, "--repeats", "1", "--size", "8x8"],
}


def outcome(capsys, argv):
    try:
        status = main(argv)
    except SystemExit as exc:                  # argparse's usage errors
        status = exc.code
    out, err = capsys.readouterr()
    assert "Traceback" not in err
    return status, out, err


@pytest.mark.parametrize("command", sorted(TIMED))
@pytest.mark.parametrize("value", ["inf", "-inf", "nan", "-nan", "Infinity", "1e999", "-1e999"])
def test_a_non_finite_time_is_refused_as_it_is_parsed(capsys, no_load, reference, command,
                                                      value):
    status, out, err = outcome(capsys, TIMED[command](reference) + ["--time", value])
    assert (status, out) == (2, "")
    assert err.splitlines()[-1] == (f"x3dtrace {command}: error: argument --time: must be a "
                                    f"finite number, not '{value}'")


@pytest.mark.parametrize("command", sorted(TIMED))
def test_a_negative_time_in_any_spelling_is_a_number(capsys, reference, command, monkeypatch):
    """argparse alone reads ``--time -1e3`` as an unknown option -1e3."""
    seen = []
    module = __import__(f"x3dtrace.commands.{command}", fromlist=["run"])
    monkeypatch.setattr(module, "run", lambda args: seen.append(args.time) or 0)
    for value, number in [("-1e3", -1000.0), ("-.5", -0.5), ("-2", -2.0)]:
        status, _, err = outcome(capsys, TIMED[command](reference) + ["--time", value])
        assert status == 0, err
        assert seen.pop() == number


def test_a_negative_camera_position_in_exponent_form_is_a_number(capsys):
    status, _, err = outcome(capsys, ["probe", CUBE, "--pixel", "4", "4", "--size", "8x8",
                                        "--camera-position", "-1e1", "0", "5"])
    assert status == 0, err


def one_line(capsys, argv) -> str:
    status, out, err = outcome(capsys, argv)
    assert (status, out) == (2, ""), err
    lines = err.splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), err
    return lines[0]


#: Each command that takes --size, as the least argv that renders.
SIZED = {
    "probe --pixel": ["probe", CUBE, "--pixel", "0", "0"],
    "probe --pass": ["probe", CUBE, "--pass", "depth"],
    "bench": ["bench", CUBE, "--repeats", "1"],
}
TOO_BIG = render_options.MAX_PIXELS + 1


@pytest.mark.parametrize("command", sorted(SIZED))
@pytest.mark.parametrize("size", ["16385x16384", "100000x100000", "0x10", "10x-3",
                                  f"{TOO_BIG}x1"])
def test_a_size_out_of_range_is_one_line_before_the_scene_is_read(capsys, no_load, command,
                                                                  size):
    line = one_line(capsys, SIZED[command] + ["--size", size])
    assert line == (f"error: image size {size} is out of range (1 to "
                    f"{16384 * 16384} pixels)")


@pytest.mark.parametrize("command", sorted(SIZED) + ["compare"])
@pytest.mark.parametrize("spp", ["1025", "100000"])
def test_spp_out_of_range_is_one_line_before_the_scene_is_read(capsys, no_load, reference,
                                                               command, spp):
    argv = SIZED[command] + ["--size", "8x8"] if command in SIZED else ["compare", CUBE,
                                                                          reference]
    assert one_line(capsys, argv + ["--spp", spp]) == \
        f"error: spp {spp} is out of range (1 to 1024)"


@pytest.mark.parametrize("command", sorted(SIZED) + ["compare"])
@pytest.mark.parametrize("flag, value, message", [
    ("--threads", "5000", "threads must be a whole number, 1 to 1024, not 5000"),
    ("--tessellation", "1000", "tessellation must be a whole number of segments, 4 to 512, "
                               + "not 1000"),
    ("--tessellation", "2", "tessellation must be a whole number of segments, 4 to 512, "
                            + "not 2"),
])
def test_scene_option_ranges_are_one_line_before_the_scene_is_read(capsys, no_load, reference,
                                                                   command, flag, value,
                                                                   message):
    argv = SIZED[command] + ["--size", "8x8"] if command in SIZED else ["compare", CUBE,
                                                                          reference]
    assert one_line(capsys, argv + [flag, value]) == f"error: {message}"


@pytest.mark.parametrize("argv, flag", [
    (["probe", CUBE, "--pixel", "0", "0", "--spp"], "--spp"),
    (["probe", CUBE, "--pixel", "0", "0", "--threads"], "--threads"),
    (["bench", CUBE, "--repeats"], "--repeats"),
    (["probe", CUBE, "--pixel", "0", "0", "--size"], "--size"),
    (["probe", CUBE, "--pixel"], "--pixel"),
])
def test_a_five_thousand_digit_number_is_a_short_refusal(capsys, no_load, argv, flag):
    digits = "9" * 5000
    value = f"{digits}x2" if flag == "--size" else digits
    status, _, err = outcome(capsys, argv + [value] + (["0"] if flag == "--pixel" else []))
    last = err.splitlines()[-1]
    assert status == 2 and last.startswith(f"x3dtrace {argv[0]}: error: argument {flag}: ")
    assert len(last) < 200 and ("5000 characters" in last or "5002 characters" in last), last


def test_bench_repeats_are_bounded(capsys, no_load):
    status, _, err = outcome(capsys, ["bench", CUBE, "--repeats", "100000000"])
    assert status == 2
    assert err.splitlines()[-1].endswith("argument --repeats: must be at most 1000, "
                                         "not 100000000")


@pytest.mark.parametrize("text, value", [("4294967296", 1 << 32), ("512M", 512 << 20),
                                         ("4G", 4 << 30), ("4GiB", 4 << 30), ("1.5g", 3 << 29),
                                         ("64k", 65536), ("2 TB", 2 << 40)])
def test_max_memory_takes_bytes_with_binary_suffixes(text, value):
    assert render_options.byte_size(text) == value


@pytest.mark.parametrize("text", ["", "0", "0.1", "-5G", "4Q", "nan", "inf", "9" * 50])
def test_max_memory_refuses_what_is_no_size(text):
    with pytest.raises(Exception, match="not a size in bytes|at least 1 byte"):
        render_options.byte_size(text)


def test_a_tiny_memory_budget_on_the_command_line_is_one_line(capsys):
    line = one_line(capsys, ["probe", CUBE, "--pixel", "0", "0", "--size", "8x8",
                             "--max-memory", "1K"])
    assert "would take" in line and "over the memory budget of 1 KiB" in line


def test_the_tessellation_range_is_the_geometry_stage_s():
    assert (render_options.MIN_TESSELLATION, render_options.MAX_TESSELLATION) == \
        (tessellate.MIN_SEGMENTS // 2, tessellate.MAX_SEGMENTS)


def test_a_time_of_a_huge_finite_value_renders(capsys):
    """1e300 s is finite: the animation stage evaluates it (a sensor's fraction stays in
    [0, 1]); nothing overflows to a traceback."""
    status, out, err = outcome(capsys, ["probe", str(SCENES / "spline.x3d"), "--pixel", "2",
                                        "2", "--size", "8x6", "--time", "1e300"])
    assert status == 0, err
    assert "nan" not in out.lower()
