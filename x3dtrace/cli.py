"""Command line entry point: ``x3dtrace COMMAND …``.

Each command lives in its own module under :mod:`x3dtrace.commands` and
exposes ``add_parser(subparsers)``, which registers its options and sets
``func``.  Those modules are light: at the top they import only the flag
declarations (:mod:`x3dtrace.commands.options`, :mod:`x3dtrace.options`), and
their ``run`` imports what the command needs, so ``x3dtrace --help`` loads no
numpy and ``compare A.png B.png`` or ``probe --field`` no renderer
(tests/unit/commands/test_light_commands.py); ``x3dtrace COMMAND …`` imports and
builds the parser of COMMAND alone.

Every failure a user can cause (bad scene, bad option, unwritable output) ends
with a one-line message on stderr and exit status 2; warnings about the scene go
to stderr as ``warning: file:line: node.field: …``.
"""

from __future__ import annotations

import argparse
import importlib
import signal
import sys
import warnings

from x3dtrace.model.errors import X3DError, X3DWarning

EXIT_OK, EXIT_FAIL, EXIT_USAGE = 0, 1, 2

#: Command modules, in the order ``--help`` lists them.
COMMANDS = ("render", "animate", "probe", "compare", "bench")


def _command_of(argv) -> str | None:
    """The command ``argv`` names (its first word when that is one), else None."""
    if argv and argv[0] in COMMANDS:
        return argv[0]
    return None


def build_parser(argv=None) -> argparse.ArgumentParser:
    """The whole parser; given the ``argv`` of one command, only that command's module is
    imported and its parser built (the others are bare names: nothing shows their flags
    or help then)."""
    ap = argparse.ArgumentParser(prog="x3dtrace",
                                 description="Ray-trace X3D scenes with the X3D lighting model.")
    sub = ap.add_subparsers(dest="command", required=True)
    only = _command_of(argv)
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
    return ap


def _show_warning(message, category, filename, lineno, file=None, line=None):
    if issubclass(category, X3DWarning):
        print(f"warning: {message}", file=sys.stderr)
    else:
        print(f"warning: {category.__name__}: {message}", file=sys.stderr)


def _terminate(signum, frame):
    raise KeyboardInterrupt


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    parser = build_parser(argv)
    args = parser.parse_args(argv)
    warnings.showwarning = _show_warning
    warnings.simplefilter("default", X3DWarning)
    signal.signal(signal.SIGTERM, _terminate)     # SIGTERM unwinds like Ctrl-C: no partial files
    try:
        return args.func(args)
    except X3DError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except OSError as exc:
        print(f"error: {exc.filename or ''}: {exc.strerror or exc}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
