"""Command line entry point: ``x3dtrace COMMAND …`` (also ``python -m x3dtrace``).

Each command lives in its own module under :mod:`x3dtrace.commands` and
exposes ``add_parser(subparsers)``, which registers its options and sets
``func``.  Those modules are light: at the top they import only the flag
declarations (:mod:`x3dtrace.commands.options`, :mod:`x3dtrace.options`), and
their ``run`` imports what the command needs, so ``x3dtrace --help`` loads no
numpy and ``compare A.png B.png`` or ``probe --field`` no renderer
(tests/unit/commands/test_light_commands.py); ``x3dtrace COMMAND …`` imports and
builds the parser of COMMAND alone.

Global options (:data:`GLOBAL_OPTIONS`), accepted before the command or after it:

* ``--debug``: an error shows its Python traceback (the exception propagates out of
  :func:`main`; the console script then exits with Python's status 1);
* ``-q/--quiet``: no line per file written (render, animate, probe --pass) and no
  report from ``compare`` (its exit status says it); commands whose answer is the
  printout (probe --pixel/--field, viewpoints, bench) still print it.  Errors and
  warnings still go to stderr: add ``--warnings ignore`` to hide the warnings;
* ``--json``: one JSON line per file written (path, scene, time, size, spp, seconds,
  warnings: :func:`x3dtrace.commands.options.report_output`) instead of the text;
  with -q the JSON lines are still printed (they were asked for);
* ``--warnings show|error|ignore``: scene warnings (:class:`X3DWarning`) on stderr as
  ``warning: file:line: node.field: …`` (show, the default), as a failure (error: the
  first one ends the command as its one-line error, exit status 2), or not at all.

Errors: every command runs through one boundary, :func:`run_command`:

* :class:`X3DError` (and an X3DWarning made an error by ``--warnings error``) → its
  one-line message, ``error: MESSAGE``, exit status 2;
* ``OSError`` → ``error: PATH: reason``, PATH as the command was given it, exit 2;
* ``KeyboardInterrupt`` (Ctrl-C, and SIGTERM, which unwinds the same way so no
  partial file is left) → ``interrupted``, exit status 130, no traceback;
* a closed stdout (``x3dtrace viewpoints S | head -1``) → nothing more, exit 141;
* anything else is a bug: ``error: internal error: TYPE: message (run with --debug for
  the traceback)``, exit status 2.

A usage mistake is argparse's usage line and message, exit status 2, with a
"did you mean" for a misspelled command, option or choice (:class:`Parser`).
"""

from __future__ import annotations

import argparse
import importlib
import os
import re
import signal
import sys
import warnings

from x3dtrace._version import __version__
from x3dtrace.model.errors import X3DError, X3DWarning

EXIT_OK, EXIT_FAIL, EXIT_USAGE = 0, 1, 2
#: Exit status after Ctrl-C or SIGTERM (128 + SIGINT), and after a closed stdout
#: (128 + SIGPIPE), as a shell reports a process those signals ended.
EXIT_INTERRUPTED, EXIT_BROKEN_PIPE = 130, 141

#: Command modules, in the order ``--help`` lists them.
COMMANDS = ("render", "animate", "probe", "compare", "viewpoints", "bench")

#: The global options: (flags, add_argument keywords).  Each is on the top-level parser
#: (dest ``global_NAME``) and on every command's parser that does not define the flag
#: itself (same dest, no default, so one given before the command is kept); :func:`main`
#: merges them into ``args.debug``, ``args.quiet``, ``args.json`` and ``args.warnings``.
GLOBAL_OPTIONS = (
    (("--debug",), {"action": "store_true",
                    "help": "show the Python traceback of an error instead of its one-line "
                            "message (for reporting a bug)"}),
    (("-q", "--quiet"), {"action": "store_true",
                         "help": "print no line per file written (errors and warnings still "
                                 "go to stderr; --warnings ignore hides warnings)"}),
    (("--json",), {"action": "store_true",
                   "help": "print one JSON line per file written (path, scene, time, size, "
                           "spp, seconds, warnings) instead of text"}),
    (("--warnings",), {"choices": ("show", "error", "ignore"), "default": "show",
                       "help": "scene warnings: show them on stderr (default), make the "
                               "first one an error (exit status 2), or ignore them"}),
)


def _dest(flags) -> str:
    return "global_" + flags[-1].lstrip("-").replace("-", "_")


class Parser(argparse.ArgumentParser):
    """argparse with a "did you mean" after a misspelled command, option or choice."""

    def error(self, message: str):
        super().error(message + suggestion(message, self))


def suggestion(message: str, parser: argparse.ArgumentParser) -> str:
    """`` (did you mean X?)`` for an argparse ``message`` about an invalid choice or
    unrecognized options of ``parser``, from the closest of its choices or option
    strings (:func:`difflib.get_close_matches`); "" when nothing is close."""
    choice = re.search(r"invalid choice: '([^']*)'", message)
    if choice:
        words = [choice.group(1)]
        names = [c for a in parser._actions if a.choices
                 for c in a.choices if isinstance(c, str)]
    elif message.startswith("unrecognized arguments: "):
        words = [w.split("=", 1)[0] for w in message.split(": ", 1)[1].split()
                 if w.startswith("-") and len(w) > 1]
        names = [s for a in parser._actions for s in a.option_strings]
    else:
        return ""
    import difflib  # only when a word is misspelt

    hints = []
    for word in words:
        close = difflib.get_close_matches(word, names, n=1, cutoff=0.6)
        if close:
            hints.append(f"{word}: did you mean {close[0]}?" if len(words) > 1
                         else f"did you mean {close[0]}?")
    return f" ({'; '.join(hints)})" if hints else ""


def _command_of(argv) -> str | None:
    """The command ``argv`` names (its first word that is not a global option, when
    that is a command), else None."""
    flags = {s for flags, _ in GLOBAL_OPTIONS for s in flags}
    words = list(argv)
    while words and (words[0] in flags or words[0].startswith("--warnings=")):
        words = words[2 if words[0] == "--warnings" else 1:]
    if words and words[0] in COMMANDS:
        return words[0]
    return None


def subparsers(parser: argparse.ArgumentParser) -> dict[str, argparse.ArgumentParser]:
    """``{command: its parser}`` of a parser :func:`build_parser` made."""
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            return dict(action.choices)
    return {}


def _add_global_options(p: argparse.ArgumentParser, top: bool) -> None:
    taken = set(p._option_string_actions)
    group = p.add_argument_group("global options", None if top else
                                 "also accepted before the command")
    for flags, kw in GLOBAL_OPTIONS:
        if taken.intersection(flags):
            continue                       # the command's own flag (animate -q, compare --json)
        group.add_argument(*flags, dest=_dest(flags),
                           **(kw if top else {**kw, "default": argparse.SUPPRESS}))


def build_parser(argv=None) -> argparse.ArgumentParser:
    """The whole parser; given the ``argv`` of one command, only that command's module is
    imported and its parser built (the others are bare names: nothing shows their flags
    or help then)."""
    ap = Parser(prog="x3dtrace",
                description="Ray-trace X3D and Classic VRML scenes with the X3D lighting model.")
    ap.add_argument("--version", action="version", version=f"x3dtrace {__version__}",
                    help="print the version and exit")
    _add_global_options(ap, top=True)
    sub = ap.add_subparsers(dest="command", required=True, metavar="COMMAND",
                            title="commands", help="run 'x3dtrace COMMAND --help' for its options")
    only = _command_of(argv) if argv is not None else None
    for name in COMMANDS:
        if only is not None and name != only:
            sub.add_parser(name)
            continue
        try:
            module = importlib.import_module(f".commands.{name}", __package__)
        except ModuleNotFoundError as exc:
            if exc.name != f"{__package__}.commands.{name}":
                raise
            continue                      # a command not built yet
        module.add_parser(sub)
    for name, p in subparsers(ap).items():
        if only is None or name == only:
            _add_global_options(p, top=False)
    return ap


def _show_warning(message, category, filename, lineno, file=None, line=None):
    if issubclass(category, X3DWarning):
        from x3dtrace.commands.options import WARNINGS

        WARNINGS.add()
        print(f"warning: {message}", file=sys.stderr)
    else:
        print(f"warning: {category.__name__}: {message}", file=sys.stderr)


def _terminate(signum, frame):
    raise KeyboardInterrupt


def error_line(exc: BaseException) -> str:
    """The one line (without ``error: ``) an exception from a command is reported as
    (the module docstring's table)."""
    if isinstance(exc, (X3DError, X3DWarning)):
        text = str(exc)
    elif isinstance(exc, OSError):
        reason = exc.strerror or str(exc)
        if exc.filename is not None:
            path = os.fsdecode(exc.filename) if isinstance(exc.filename, bytes) \
                else str(exc.filename)
            if exc.filename2 is not None:
                path += f" -> {os.fsdecode(exc.filename2)}"
            text = f"{path}: {reason}"
        else:
            text = reason
    else:
        detail = str(exc)
        kind = type(exc).__name__
        text = (f"internal error: {kind}: {detail}" if detail else f"internal error: {kind}") \
            + " (run with --debug for the traceback)"
    return " ".join(text.split()) or type(exc).__name__


def run_command(func, args, debug: bool = False) -> int:
    """``func(args)``'s exit status, or the status of its failure after one line on
    stderr (the module docstring); with ``debug`` every exception propagates."""
    try:
        return func(args)
    except KeyboardInterrupt:
        if debug:
            raise
        print("interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except BrokenPipeError:
        if debug:
            raise
        try:                                  # no flush error at exit either
            devnull = os.open(os.devnull, os.O_WRONLY)
            os.dup2(devnull, sys.stdout.fileno())
        except (OSError, ValueError):
            pass
        return EXIT_BROKEN_PIPE
    except Exception as exc:
        if debug:
            raise
        print(f"error: {error_line(exc)}", file=sys.stderr)
        return EXIT_USAGE


def parse(argv) -> argparse.Namespace:
    """Parse ``argv`` (usage errors exit with status 2 and a "did you mean") and merge
    the global options into ``args.debug``, ``args.quiet``, ``args.json``,
    ``args.warnings``."""
    parser = build_parser(argv)
    args, extras = parser.parse_known_args(argv)
    if extras:
        where = subparsers(parser).get(args.command, parser)
        where.error(f"unrecognized arguments: {' '.join(extras)}")
    for flags, _ in GLOBAL_OPTIONS:
        dest = _dest(flags)
        name = dest[len("global_"):]
        if name in ("quiet", "json"):          # a command's own flag of that name, or global
            setattr(args, name, bool(getattr(args, name, False)) or getattr(args, dest))
        else:
            setattr(args, name, getattr(args, dest))
    return args


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else [str(a) for a in argv]
    words = argv[:argv.index("--")] if "--" in argv else argv
    debug = "--debug" in words
    try:
        args = parse(argv)
    except SystemExit:
        raise
    except Exception as exc:                  # a command module that fails to import
        if debug:
            raise
        print(f"error: {error_line(exc)}", file=sys.stderr)
        return EXIT_USAGE
    from x3dtrace.commands.options import WARNINGS

    WARNINGS.__init__()
    try:
        previous = signal.signal(signal.SIGTERM, _terminate)   # SIGTERM unwinds like Ctrl-C
    except ValueError:                        # not the main thread: leave signals alone
        previous = None
    try:
        with warnings.catch_warnings():
            warnings.showwarning = _show_warning
            action = {"show": "default", "error": "error", "ignore": "ignore"}[args.warnings]
            warnings.simplefilter(action, X3DWarning)
            return run_command(args.func, args, args.debug)
    finally:
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)


if __name__ == "__main__":
    sys.exit(main())
