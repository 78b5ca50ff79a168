"""Options shared by the commands that render a scene (render, animate, probe, compare, bench).

The render flags are generated from the :class:`~x3dtrace.options.RenderOptions`
fields (:func:`add_render_options`), so every such command takes the same set;
SCENE, --size, --allow-outside and each command's own flags are declared here or
in the command.
"""

from __future__ import annotations

import argparse
import dataclasses
from pathlib import Path

from x3dtrace.options import RenderOptions, cli_fields, flag_of, positive_int, size

__all__ = ["add_allow_outside", "add_render_options", "add_scene_options", "load_scene",
           "positive_int", "render_kwargs", "size"]


def add_render_options(p, spp_default: int = 4, overrides: dict | None = None,
                       options=None) -> None:
    """One flag per field of ``options`` with ``cli`` metadata (:func:`x3dtrace.options.option`):
    its spelling, parser, choices, help and default come from the field.

    p : a parser or argument group; spp_default : this command's --spp default;
    overrides : ``{field name: add_argument keywords}`` for one command (e.g. animate's
    threads default); options : the dataclass to read (default :class:`RenderOptions`).
    """
    overrides = {"spp": {"default": spp_default}, **(overrides or {})}
    for f in cli_fields(options or RenderOptions):
        meta = f.metadata
        default = f.default if f.default is not dataclasses.MISSING else f.default_factory()
        kw = {"dest": f.name, "default": default, "help": meta["help"]}
        if isinstance(default, bool):
            kw["action"] = argparse.BooleanOptionalAction if default else "store_true"
        else:
            if meta.get("type") is not None:
                kw["type"] = meta["type"]
            if meta.get("choices") is not None:
                kw["choices"] = meta["choices"]
        kw.update(overrides.get(f.name, {}))
        p.add_argument(flag_of(f), **kw)


def add_allow_outside(p) -> None:
    p.add_argument("--allow-outside", action="append", default=[], metavar="DIR",
                   help="let Inline and texture URLs read files under DIR too")


def add_scene_options(p: argparse.ArgumentParser, spp_default: int = 4,
                      size_default=(640, 480), overrides: dict | None = None,
                      many: bool = False) -> None:
    """SCENE, --size, --allow-outside and the render flags (:func:`add_render_options`).

    many : take one or more scenes (``args.scenes``, a list) instead of one
    (``args.scene``)."""
    if many:
        p.add_argument("scenes", nargs="+", type=Path, metavar="SCENE",
                       help="X3D files (XML or Classic VRML encoding), rendered one after "
                            "the other in this process")
    else:
        p.add_argument("scene", type=Path, help="X3D file (XML or Classic VRML encoding)")
    p.add_argument("--size", type=size, default=size_default,
                   help=f"WIDTHxHEIGHT (default {size_default[0]}x{size_default[1]})")
    add_render_options(p, spp_default, overrides)
    add_allow_outside(p)


def render_kwargs(args, options=None) -> dict:
    """RenderOptions keywords from the parsed render flags, less spp (which the commands
    pass on their own)."""
    return {f.name: getattr(args, f.name) for f in cli_fields(options or RenderOptions)
            if f.name != "spp"}


def load_scene(args):
    from x3dtrace.scene import load
    return load(args.scene, allow_outside=args.allow_outside)
