"""One error boundary for every command (issue #17 item 1): X3DError → its line, exit 2;
OSError → ``error: PATH: reason`` with the path as given, exit 2; KeyboardInterrupt →
``interrupted``, exit 130; anything else → ``error: internal error: TYPE: message (run
with --debug for the traceback)``, exit 2; ``--debug`` lets the exception through."""

import errno
import importlib
import os
import subprocess
import sys

import pytest

from tests.conftest import ROOT
from x3dtrace.cli import EXIT_BROKEN_PIPE, main, run_command
from x3dtrace.model.errors import FileLoc, X3DError

#: Each command and the least argv its parser accepts.
ARGV = {
    "render": ["s.x3d"],
    "animate": ["s.x3d", "-o", "f_%02d.png"],
    "probe": ["s.x3d", "--pixel", "0", "0"],
    "compare": ["a.png", "b.png"],
    "viewpoints": ["s.x3d"],
    "bench": ["s.x3d"],
}
HINT = " (run with --debug for the traceback)"


def raising(monkeypatch, command: str, exc: BaseException):
    """Make ``command``'s run raise ``exc`` (its parser sets ``func`` from the module's
    ``run`` when it is built, which main does after this)."""
    module = importlib.import_module(f"x3dtrace.commands.{command}")

    def run(args):
        raise exc

    monkeypatch.setattr(module, "run", run)


def outcome(capsys, *argv):
    status = main(list(argv))
    out, err = capsys.readouterr()
    return status, out, err


@pytest.mark.parametrize("command", sorted(ARGV))
def test_every_command_goes_through_the_boundary(monkeypatch, capsys, command):
    raising(monkeypatch, command, ZeroDivisionError("division by zero"))
    status, out, err = outcome(capsys, command, *ARGV[command])
    assert (status, out) == (2, "")
    assert err == f"error: internal error: ZeroDivisionError: division by zero{HINT}\n"


def test_x3d_error_is_its_one_line_message(monkeypatch, capsys):
    raising(monkeypatch, "viewpoints",
            X3DError("must be > 0", FileLoc("s.x3d", 12), "Sphere 'ball'", "radius"))
    assert outcome(capsys, "viewpoints", "s.x3d") == (
        2, "", "error: s.x3d:12: Sphere 'ball'.radius: must be > 0\n")


def test_os_error_names_the_path_the_user_gave(monkeypatch, capsys, tmp_path):
    """A real OSError from opening the scene path as given (relative, not resolved)."""
    module = importlib.import_module("x3dtrace.commands.viewpoints")
    monkeypatch.setattr(module, "run", lambda args: open(args.scene).close())
    monkeypatch.chdir(tmp_path)
    assert outcome(capsys, "viewpoints", "sub/missing.x3d") == (
        2, "", "error: sub/missing.x3d: No such file or directory\n")


@pytest.mark.parametrize("exc, line", [
    (PermissionError(errno.EACCES, os.strerror(errno.EACCES), "out/r.png"),
     f"out/r.png: {os.strerror(errno.EACCES)}"),
    (OSError(errno.EXDEV, os.strerror(errno.EXDEV), "a.png", None, "b.png"),
     f"a.png -> b.png: {os.strerror(errno.EXDEV)}"),
    (OSError(errno.ENOSPC, os.strerror(errno.ENOSPC)), os.strerror(errno.ENOSPC)),
])
def test_os_errors(monkeypatch, capsys, exc, line):
    raising(monkeypatch, "render", exc)
    assert outcome(capsys, "render", "s.x3d") == (2, "", f"error: {line}\n")


def test_keyboard_interrupt_is_status_130_without_a_traceback(monkeypatch, capsys):
    raising(monkeypatch, "animate", KeyboardInterrupt())
    assert outcome(capsys, "animate", *ARGV["animate"]) == (130, "", "interrupted\n")


@pytest.mark.parametrize("exc, line", [
    (RecursionError("maximum recursion depth exceeded"),
     "internal error: RecursionError: maximum recursion depth exceeded"),
    (MemoryError(), "internal error: MemoryError"),
    (ValueError("two\nlines"), "internal error: ValueError: two lines"),
])
def test_other_exceptions_are_one_line_internal_errors(monkeypatch, capsys, exc, line):
    raising(monkeypatch, "probe", exc)
    assert outcome(capsys, "probe", *ARGV["probe"]) == (2, "", f"error: {line}{HINT}\n")


@pytest.mark.parametrize("where", ["before", "after"])
@pytest.mark.parametrize("exc", [ZeroDivisionError("boom"), X3DError("bad"),
                                 FileNotFoundError(2, "No such file", "x")])
def test_debug_lets_the_exception_through(monkeypatch, capsys, exc, where):
    raising(monkeypatch, "viewpoints", exc)
    argv = ["--debug", "viewpoints", "s.x3d"] if where == "before" else \
        ["viewpoints", "s.x3d", "--debug"]
    with pytest.raises(type(exc)):
        main(argv)


def test_debug_shows_the_traceback_of_a_real_failure(tmp_path):
    missing = tmp_path / "missing.x3d"
    plain = subprocess.run([sys.executable, "-m", "x3dtrace", "viewpoints", str(missing)],
                           capture_output=True, text=True, cwd=ROOT, timeout=60, check=False)
    assert plain.returncode == 2 and "Traceback" not in plain.stderr
    assert plain.stderr.startswith("error: ") and plain.stderr.count("\n") == 1
    assert str(missing) in plain.stderr
    debug = subprocess.run([sys.executable, "-m", "x3dtrace", "--debug", "viewpoints",
                            str(missing)], capture_output=True, text=True, cwd=ROOT,
                           timeout=60, check=False)
    assert debug.returncode != 0
    assert debug.stderr.startswith("Traceback (most recent call last):")
    assert "x3dtrace.model.errors.X3DError" in debug.stderr and str(missing) in debug.stderr


def test_a_closed_stdout_ends_quietly(capsys):
    def run(args):
        raise BrokenPipeError(errno.EPIPE, "Broken pipe")

    assert run_command(run, None) == EXIT_BROKEN_PIPE
    assert capsys.readouterr().err == ""
