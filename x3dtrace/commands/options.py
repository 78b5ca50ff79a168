"""Options shared by the commands that render (render, animate, probe, bench)."""

from __future__ import annotations

import argparse
from pathlib import Path


def size(text: str) -> tuple[int, int]:
    try:
        w, h = text.lower().split("x")
        return int(w), int(h)
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"size must be WIDTHxHEIGHT, e.g. 640x480, not {text!r}") from None


def positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a whole number") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be at least 1, not {value}")
    return value


def add_scene_options(p: argparse.ArgumentParser, spp_default: int = 4,
                      size_default=(640, 480)) -> None:
    """SCENE, --size, --spp, --viewpoint, --tessellation, --threads and the switches."""
    p.add_argument("scene", type=Path, help="X3D file (XML encoding)")
    p.add_argument("--size", type=size, default=size_default,
                   help=f"WIDTHxHEIGHT (default {size_default[0]}x{size_default[1]})")
    p.add_argument("--spp", type=positive_int, default=spp_default,
                   help="samples per pixel: 1 = one ray through each pixel centre, k² = a "
                        f"k×k grid (default {spp_default})")
    p.add_argument("--viewpoint", help="DEF name or description of the viewpoint to use")
    p.add_argument("--tessellation", type=positive_int,
                   help="fixed segments around Sphere/Cone/Cylinder (default: chosen from "
                        "each one's size on screen)")
    p.add_argument("--threads", type=positive_int, default=2)
    p.add_argument("--straighten-horizon", action="store_true",
                   help="remove the viewpoint's roll, as the X_ITE browser does")
    p.add_argument("--seed-splines", action="store_true",
                   help="spline interpolators in the course seed's simplified form")
    p.add_argument("--allow-outside", action="append", default=[], metavar="DIR",
                   help="let Inline and texture URLs read files under DIR too")
    p.add_argument("--shadows", choices=("x3d", "all", "none"), default="x3d",
                   help="which lights cast ray-traced shadows: those with shadows TRUE "
                        "(x3d, default), every light, or none")
    p.add_argument("--texture-mode", choices=("modulate", "replace"), default="modulate",
                   help="texture × colour (X3D 4, default) or the X3D 3 replace tables")
    p.add_argument("--texture-filter", choices=("trilinear", "xite"), default="trilinear",
                   help="trilinear mip-mapping (default) or the filter of X_ITE's reference "
                        "renders (point-decimated mip levels, GL NEAREST_MIPMAP_LINEAR; it "
                        "aliases), for comparing with them")


def render_kwargs(args) -> dict:
    """RenderOptions keywords from the parsed shared options."""
    return dict(viewpoint=args.viewpoint, tessellation=args.tessellation, threads=args.threads,
                straighten_horizon=args.straighten_horizon, seed_splines=args.seed_splines,
                shadows=args.shadows, texture_mode=args.texture_mode,
                texture_filter=args.texture_filter)


def load_scene(args):
    from x3dtrace.scene import load
    return load(args.scene, allow_outside=args.allow_outside)
