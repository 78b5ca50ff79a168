"""CLI manners (issue #15 item 4): --version and ``python -m x3dtrace``, help on every
option, "did you mean", the SCENE argument's description, -q, --json and --warnings."""

import argparse
import json
import subprocess
import sys

import numpy as np
import pytest
from PIL import Image

import x3dtrace
from tests.conftest import ROOT, SCENES, x3d
from x3dtrace.cli import build_parser, main, subparsers

#: How every command describes its scene argument.
SCENE_HELP = "X3D or Classic VRML file (.x3d, .x3dv, .wrl, gzipped too)"
#: A scene with exactly one X3DWarning (an unknown node) at load.
WARNS = x3d('<Viewpoint DEF="v"/><NoSuchNode/><Shape><Box/></Shape>')


@pytest.fixture
def warns(tmp_path):
    path = tmp_path / "warns.x3d"
    path.write_text(WARNS)
    return path


def usage_error(capsys, *argv) -> str:
    """stderr of a usage error (which must exit with status 2)."""
    with pytest.raises(SystemExit) as exc:
        main(list(argv))
    assert exc.value.code == 2
    return capsys.readouterr().err


# -- --version, python -m x3dtrace ----------------------------------------------------------------
def test_version(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["--version"])
    assert exc.value.code == 0
    assert capsys.readouterr().out == f"x3dtrace {x3dtrace.__version__}\n"


def test_python_dash_m_runs_the_cli(tmp_path):
    image = np.full((4, 6, 3), 9, np.uint8)
    Image.fromarray(image).save(tmp_path / "a.png")
    run = [sys.executable, "-m", "x3dtrace"]
    version = subprocess.run([*run, "--version"], capture_output=True, text=True, cwd=ROOT,
                             timeout=60, check=False)
    assert version.returncode == 0 and version.stdout.strip() == \
        f"x3dtrace {x3dtrace.__version__}"
    same = subprocess.run([*run, "compare", tmp_path / "a.png", tmp_path / "a.png", "--json"],
                          capture_output=True, text=True, cwd=ROOT, timeout=60, check=False)
    assert same.returncode == 0 and json.loads(same.stdout)["passed"] is True
    bad = subprocess.run([*run, "rendr"], capture_output=True, text=True, cwd=ROOT,
                         timeout=60, check=False)
    assert bad.returncode == 2 and "did you mean render?" in bad.stderr
    assert bad.stderr.startswith("usage: x3dtrace ")         # not "__main__.py"


# -- help -------------------------------------------------------------------------------------------
def all_parsers():
    top = build_parser()
    return {"x3dtrace": top, **{f"x3dtrace {n}": p for n, p in subparsers(top).items()}}


def test_every_option_of_every_command_has_help():
    parsers = all_parsers()
    assert set(parsers) >= {"x3dtrace render", "x3dtrace animate", "x3dtrace probe",
                            "x3dtrace compare", "x3dtrace viewpoints", "x3dtrace bench"}
    for name, parser in parsers.items():
        for action in parser._actions:
            if isinstance(action, argparse._HelpAction):
                continue
            assert action.help and action.help.strip(), (name, action.option_strings
                                                         or action.dest)
            assert action.help != argparse.SUPPRESS, (name, action.dest)
    (commands,) = [a for a in parsers["x3dtrace"]._actions
                   if isinstance(a, argparse._SubParsersAction)]
    for choice in commands._choices_actions:                  # the listing in --help
        assert choice.help, choice.dest


def test_help_of_every_command_renders(capsys):
    for name in subparsers(build_parser()):
        with pytest.raises(SystemExit) as exc:
            main([name, "--help"])
        assert exc.value.code == 0
        out = capsys.readouterr().out
        assert out.startswith(f"usage: x3dtrace {name}") and "global options" in out


@pytest.mark.parametrize("command, dest", [("probe", "scene"), ("animate", "scene"),
                                           ("bench", "scene"), ("viewpoints", "scene"),
                                           ("render", "scenes")])
def test_the_scene_argument_names_both_encodings(command, dest):
    (action,) = [a for a in subparsers(build_parser())[command]._actions if a.dest == dest]
    expected = SCENE_HELP.replace("file", "files") if dest == "scenes" else SCENE_HELP
    assert action.help.startswith(expected)
    compare = subparsers(build_parser())["compare"]
    (a,) = [x for x in compare._actions if x.dest == "a"]
    assert SCENE_HELP in a.help


# -- did you mean -----------------------------------------------------------------------------------
@pytest.mark.parametrize("argv, hint", [
    (["rendr", "s.x3d"], "(did you mean render?)"),
    (["viewpoint", "s.x3d"], "(did you mean viewpoints?)"),
    (["render", "s.x3d", "--shadwos", "all"], "(did you mean --shadows?)"),
    (["render", "s.x3d", "--tesselation", "8"], "(did you mean --tessellation?)"),
    (["compare", "a.png", "b.png", "--tolerence", "3"], "(did you mean --tolerance?)"),
    (["render", "s.x3d", "--shadows", "al"], "(did you mean all?)"),
    (["probe", "s.x3d", "--pass", "norml"], "(did you mean normal?)"),
    (["--jsno", "probe", "s.x3d", "--pixel", "0", "0"], "(did you mean --json?)"),
    (["render", "s.x3d", "--camera-positon", "0", "0", "1"], "(did you mean --camera-position?)"),
])
def test_a_misspelling_gets_a_suggestion(capsys, argv, hint):
    err = usage_error(capsys, *argv)
    last = err.strip().splitlines()[-1]
    assert last.endswith(hint), err


def test_a_misspelled_option_shows_the_commands_usage(capsys):
    err = usage_error(capsys, "render", "s.x3d", "--shadwos", "all")
    assert err.startswith("usage: x3dtrace render ")
    assert "x3dtrace render: error: unrecognized arguments: --shadwos" in err


def test_nothing_close_gets_no_suggestion(capsys):
    err = usage_error(capsys, "render", "s.x3d", "--zzzzzz")
    assert err.strip().endswith("unrecognized arguments: --zzzzzz")


# -- -q, --json ---------------------------------------------------------------------------------
def test_json_one_line_per_output(tmp_path, capsys, warns):
    out = tmp_path / "n.png"
    assert main(["probe", str(warns), "--pass", "normal", "--size", "8x6", "-o", str(out),
                 "--json"]) == 0
    captured = capsys.readouterr()
    (line,) = captured.out.splitlines()
    record = json.loads(line)
    assert record["path"] == str(out) and record["scene"] == str(warns)
    assert record["size"] == [8, 6] and record["time"] == 0.0 and record["spp"] == 1
    assert record["warnings"] == 1 and captured.err.count("warning: ") == 1
    assert record["seconds"] >= 0 and record["files"] == [str(out), str(out.with_suffix(".npy"))]


@pytest.mark.parametrize("where", ["before", "after"])
def test_global_flags_go_before_or_after_the_command(tmp_path, capsys, where):
    out = tmp_path / "n.png"
    rest = ["probe", str(SCENES / "cube.x3d"), "--pass", "depth", "--size", "8x6", "-o",
            str(out)]
    argv = ["--json", *rest] if where == "before" else [*rest, "--json"]
    assert main(argv) == 0
    assert json.loads(capsys.readouterr().out)["path"] == str(out)
    argv = ["-q", *rest] if where == "before" else [*rest, "-q"]
    assert main(argv) == 0
    assert capsys.readouterr().out == ""


def test_quiet_keeps_warnings_and_errors_on_stderr(tmp_path, capsys, warns):
    assert main(["-q", "probe", str(warns), "--pass", "normal", "--size", "8x6", "-o",
                 str(tmp_path / "n.png")]) == 0
    captured = capsys.readouterr()
    assert captured.out == "" and captured.err.startswith("warning: ")
    assert main(["-q", "viewpoints", str(tmp_path / "missing.x3d")]) == 2
    assert capsys.readouterr().err.startswith("error: ")


def test_quiet_compare_prints_nothing_and_keeps_its_exit_status(tmp_path, capsys):
    image = np.full((4, 6, 3), 100, np.uint8)
    Image.fromarray(image).save(tmp_path / "a.png")
    image[1, 1] += 50
    Image.fromarray(image).save(tmp_path / "b.png")
    assert main(["compare", str(tmp_path / "a.png"), str(tmp_path / "a.png"), "-q"]) == 0
    assert main(["compare", str(tmp_path / "a.png"), str(tmp_path / "b.png"), "-q"]) == 1
    assert capsys.readouterr() == ("", "")


# -- --warnings -------------------------------------------------------------------------------------
def test_warnings_error_makes_a_warning_a_one_line_failure(capsys, warns):
    assert main(["viewpoints", str(warns), "--warnings", "error"]) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    assert captured.err == f"error: {warns}:1: NoSuchNode: unknown node: <NoSuchNode> ignored\n"


def test_warnings_error_fails_a_render_too(tmp_path, capsys, warns):
    out = tmp_path / "r.png"
    assert main(["--warnings", "error", "render", str(warns), "-o", str(out), "--size",
                 "8x6"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and "NoSuchNode" in err and err.count("\n") == 1
    assert not out.exists()


def test_warnings_show_and_ignore(capsys, warns):
    assert main(["viewpoints", str(warns)]) == 0
    assert capsys.readouterr().err == \
        f"warning: {warns}:1: NoSuchNode: unknown node: <NoSuchNode> ignored\n"
    assert main(["viewpoints", str(warns), "--warnings", "ignore"]) == 0
    assert capsys.readouterr().err == ""


def test_warnings_settings_do_not_leak_out_of_main(warns, capsys):
    import warnings

    assert main(["viewpoints", str(warns), "--warnings", "error"]) == 2
    with warnings.catch_warnings(record=True) as seen:
        warnings.simplefilter("always")
        x3dtrace.load(warns)                     # a warning again, not an exception
    assert len(seen) == 1


@pytest.mark.parametrize("argv", [["--warnings", "ignore", "viewpoints"],
                                  ["--warnings=ignore", "-q", "viewpoints"],
                                  ["--debug", "viewpoints"]])
def test_only_the_named_command_is_built_after_global_flags(argv):
    from x3dtrace.cli import _command_of

    assert _command_of([*argv, "s.x3d"]) == "viewpoints"
    built = subparsers(build_parser([*argv, "s.x3d"]))
    assert any(a.dest == "scene" for a in built["viewpoints"]._actions)
    assert [a for a in built["render"]._actions if a.option_strings != ["-h", "--help"]] == []
