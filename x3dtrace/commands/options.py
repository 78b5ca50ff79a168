"""Options shared by the commands that render a scene (render, animate, probe, compare, bench),
and the one way a command reports what it wrote.

The scene options are generated from the :class:`~x3dtrace.options.RenderOptions`
fields (:func:`add_render_options`: one flag per field with ``cli`` metadata, a
nested field such as ``camera`` giving one flag per field of its dataclass), plus
--allow-outside; every such command puts them in one argument group titled
:data:`SCENE_GROUP`, so they take the same set (tests/unit/test_options.py compares
the parsers).  SCENE and --size are declared here too; each command's own flags in
the command.

:func:`report_output` prints the one line per written file (or its JSON record with
--json, or nothing with -q); :data:`WARNINGS` counts the scene warnings the CLI shows,
so each record says how many came since the previous one.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import re
import sys
from pathlib import Path

from x3dtrace.options import (
    RenderOptions,
    check_size,
    cli_fields,
    cli_flags,
    finite_float,
    positive_int,
    size,
)

__all__ = ["RENDER_SPP", "SCENE_GROUP", "SCENE_HELP", "WARNINGS", "accept_negative_numbers",
           "add_allow_outside", "add_render_options", "add_scene_group", "add_scene_options",
           "add_time", "check_scene_args", "finite_float", "load_scene", "positive_int",
           "render_kwargs", "report_output", "size"]

#: ``render``'s default --spp, which ``compare`` (and ``animate``) share, so that
#: ``render S -o r.png`` then ``compare S r.png`` render the same pixels.
RENDER_SPP = 4
#: The title of the argument group holding the scene options.
SCENE_GROUP = "scene options"
#: How every command describes its SCENE argument.
SCENE_HELP = "X3D or Classic VRML file (.x3d, .x3dv, .wrl, gzipped too)"


def add_render_options(p, spp_default: int = RENDER_SPP, overrides: dict | None = None,
                       options=None) -> None:
    """One flag per option flag of ``options`` (:func:`x3dtrace.options.cli_flags`): its
    spelling, parser, number of words, choices, help and default come from the field.

    p : a parser or argument group; spp_default : this command's --spp default;
    overrides : ``{dest: add_argument keywords}`` for one command (e.g. animate's
    threads default); options : the dataclass to read (default :class:`RenderOptions`).
    """
    overrides = {"spp": {"default": spp_default}, **(overrides or {})}
    for flag in cli_flags(options or RenderOptions):
        meta, default = flag.field.metadata, flag.default
        kw = {"dest": flag.dest, "default": default, "help": meta["help"]}
        if isinstance(default, bool):
            kw["action"] = argparse.BooleanOptionalAction if default else "store_true"
        else:
            for key in ("type", "choices", "nargs", "metavar"):
                if meta.get(key) is not None:
                    kw[key] = meta[key]
        kw.update(overrides.get(flag.dest, {}))
        p.add_argument(flag.flag, **kw)


def add_allow_outside(p) -> None:
    p.add_argument("--allow-outside", action="append", default=[], metavar="DIR",
                   help="let Inline and texture URLs read files under DIR too")


#: What argparse takes for a negative number rather than an option: its own -1 and -.5,
#: and also -1e3, -1.5e-3, -inf and -nan (argparse 3.11 reads ``--time -1e3`` and
#: ``--camera-position -1e3 0 5`` as an unknown option ``-1e3``, and ``--time -inf`` as a
#: missing value, instead of handing the word to the flag's parser).
NEGATIVE_NUMBER = re.compile(r"^-(?:\.?\d|inf(?:inity)?$|nan$)", re.IGNORECASE)


def accept_negative_numbers(p: argparse.ArgumentParser) -> None:
    """Let the flags of ``p`` take every negative number (:data:`NEGATIVE_NUMBER`) as their
    value; their parsers then refuse what is not finite, with their own message."""
    p._negative_number_matcher = NEGATIVE_NUMBER


def add_time(p, help: str = "seconds after load (default 0)") -> None:
    """``--time T``: a finite number of seconds (:func:`finite_float`: nan, inf, -inf and
    1e999 are refused as the flag is parsed, one line and exit status 2)."""
    p.add_argument("--time", type=finite_float, default=0.0, help=help)


def add_scene_group(p: argparse.ArgumentParser, spp_default: int = RENDER_SPP,
                    overrides: dict | None = None):
    """The scene options (the render flags and --allow-outside) in their own group of
    ``p``; returns the group.  ``p`` takes negative numbers as values
    (:func:`accept_negative_numbers`)."""
    accept_negative_numbers(p)
    group = p.add_argument_group(SCENE_GROUP, "how the scene is rendered (the same flags "
                                              "for render, animate, probe, compare, bench)")
    add_render_options(group, spp_default, overrides)
    add_allow_outside(group)
    return group


def add_scene_options(p: argparse.ArgumentParser, spp_default: int = RENDER_SPP,
                      size_default=(640, 480), overrides: dict | None = None,
                      many: bool = False) -> None:
    """SCENE, --size and the scene options (:func:`add_scene_group`).

    many : take one or more scenes (``args.scenes``, a list) instead of one
    (``args.scene``)."""
    if many:
        p.add_argument("scenes", nargs="+", type=Path, metavar="SCENE",
                       help=SCENE_HELP.replace("file", "files") + ", rendered one after "
                            "the other in this process")
    else:
        p.add_argument("scene", type=Path, help=SCENE_HELP)
    p.add_argument("--size", type=size, default=size_default,
                   help=f"WIDTHxHEIGHT (default {size_default[0]}x{size_default[1]})")
    add_scene_group(p, spp_default, overrides)


def render_kwargs(args, options=None) -> dict:
    """RenderOptions keywords from the parsed render flags, less spp (which the commands
    pass on their own); a nested option (``camera``) is rebuilt from its flags, None
    when none of them was given."""
    options = options or RenderOptions
    kwargs, nested = {}, {}
    for flag in cli_flags(options):
        value = getattr(args, flag.dest)
        if flag.outer is None:
            kwargs[flag.dest] = value
        else:
            nested.setdefault(flag.outer, {})[flag.field.name] = value
    for f in cli_fields(options):
        if f.name in nested:
            given = {k: v for k, v in nested[f.name].items() if v is not None}
            kwargs[f.name] = f.metadata["nested"](**given) if given else None
    kwargs.pop("spp", None)
    return kwargs


def check_scene_args(args, image_size: tuple[int, int] | None = None) -> RenderOptions:
    """The scene options of ``args`` checked before any work, each a one-line X3DError
    (exit status 2): --size and --spp in range (:func:`x3dtrace.options.check_size`;
    ``image_size`` instead of ``args.size`` where an image gives the size) and every
    other value as :class:`RenderOptions` checks it (threads, tessellation, memory…).
    Returns the options."""
    width, height = image_size if image_size is not None else args.size
    check_size(width, height, args.spp)
    defaults = {f.name: f.default for f in dataclasses.fields(RenderOptions)}
    given = {name: value for name, value in render_kwargs(args).items()
             if value is not None or defaults.get(name) is None}   # animate's threads: None
    return RenderOptions(spp=args.spp, **given)


def load_scene(args):
    from x3dtrace.scene import load
    return load(args.scene, allow_outside=args.allow_outside)


# -- what a command wrote: one line each ----------------------------------------------------
class WarningCounter:
    """Scene warnings shown so far (the CLI's warning hook calls :meth:`add`)."""

    def __init__(self):
        self.total = 0
        self._reported = 0

    def add(self) -> None:
        self.total += 1

    def take(self) -> int:
        """Warnings since the previous :meth:`take`."""
        count, self._reported = self.total - self._reported, self.total
        return count


#: The counter of the running command.
WARNINGS = WarningCounter()


def report_output(args, text: str | None, path=None, *, scene=None, time=None, size=None,
                  spp=None, seconds=None, **extra) -> None:
    """Report one written output on stdout, the one way every command does it.

    Plain: ``text`` (when not None).  ``--json``: instead, one JSON object on one line,
    ``{"path", "scene", "time", "size": [w, h], "spp", "seconds", "warnings", …extra}``
    (warnings: scene warnings shown since the previous record).  ``-q``: nothing
    (but the JSON line, when --json is given as well).  Errors and warnings go to
    stderr whatever these say.
    """
    if getattr(args, "json", False):
        record = {"path": None if path is None else str(path),
                  "scene": None if scene is None else str(scene), "time": time,
                  "size": None if size is None else list(size), "spp": spp,
                  "seconds": None if seconds is None else round(float(seconds), 6),
                  "warnings": WARNINGS.take(), **extra}
        print(json.dumps(record, allow_nan=False, default=str))
    elif text is not None and not getattr(args, "quiet", False):
        print(text)
    sys.stdout.flush()
