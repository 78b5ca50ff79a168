"""``x3dtrace viewpoints SCENE``: every Viewpoint and OrthoViewpoint, with the index
``--viewpoint`` accepts.

    x3dtrace viewpoints SCENE [--time T] [--json]

One line per viewpoint, in the order ``--viewpoint N`` counts them (from 0):
index, type, DEF, description, position, orientation, fieldOfView (the field
values at --time, in the viewpoint's own coordinates), and, when Transforms move
it, its world position and orientation (the frame --camera-position,
--camera-orientation and --look-at use).  ``*`` marks the one rendered without
--viewpoint.  ``--json``: one JSON line, ``{"scene": …, "viewpoints": [record, …]}``
with the fields of :class:`x3dtrace.frame.camera.ViewpointInfo`.
"""

from __future__ import annotations

import json
from pathlib import Path

from x3dtrace.commands.options import SCENE_HELP, add_allow_outside, finite_float, load_scene


def _numbers(values) -> str:
    if isinstance(values, float):
        return f"{values:.6g}"
    return " ".join(f"{v:.6g}" for v in values)


def _close(a, b) -> bool:
    return all(abs(x - y) < 1e-9 for x, y in zip(a, b))


def _same_rotation(a, b) -> bool:
    """Two axis-angle rotations alike: both none, or the same (or negated) axis and angle."""
    if abs(a[3]) < 1e-9 or not any(a[:3]):
        return abs(b[3]) < 1e-9 or not any(b[:3])
    return _close(a, b) or _close(a, [-v for v in b])


def _unit(rotation):
    """An axis-angle with its axis normalised (as the world orientation is)."""
    norm = sum(x * x for x in rotation[:3]) ** 0.5
    return rotation if norm == 0 else [*(x / norm for x in rotation[:3]), rotation[3]]


def format_viewpoints(infos) -> str:
    """The text listing: a header and one line per viewpoint (or a line saying none)."""
    if not infos:
        return "no Viewpoint or OrthoViewpoint: the default view (position 0 0 10, " \
               "orientation 0 0 1 0, fieldOfView 0.785398)\n"
    lines = []
    for v in infos:
        mark = "*" if v.bound else " "
        names = f"DEF {v.def_name}" if v.def_name else "no DEF"
        if v.description:
            names += f", description {v.description!r}"
        lines.append(f"{mark}{v.index:>3}  {v.type} ({names})  {v.file}:{v.line}")
        lines.append(f"       position {_numbers(v.position)}  orientation "
                     f"{_numbers(v.orientation)}  fieldOfView {_numbers(v.field_of_view)}")
        if not (_close(v.position, v.world_position)
                and _same_rotation(_unit(v.orientation), v.world_orientation)):
            lines.append(f"       world position {_numbers(v.world_position)}  orientation "
                         f"{_numbers(v.world_orientation)}")
    return "\n".join(lines) + "\n"


def run(args) -> int:
    scene = load_scene(args)
    infos = scene.viewpoints_at(args.time)
    if args.json:
        print(json.dumps({"scene": str(args.scene), "time": args.time,
                          "viewpoints": [v.as_dict() for v in infos]}, allow_nan=False))
    else:
        print(format_viewpoints(infos), end="")
    return 0


def add_parser(sub) -> None:
    p = sub.add_parser(
        "viewpoints", help="list the scene's viewpoints, with the index --viewpoint takes",
        description="List every Viewpoint and OrthoViewpoint of SCENE in the order "
                    "--viewpoint N counts them (from 0): DEF, description, position, "
                    "orientation, fieldOfView, and the world pose when Transforms move it. "
                    "* marks the one rendered by default.")
    p.add_argument("scene", type=Path, help=SCENE_HELP)
    p.add_argument("--time", type=finite_float, default=0.0,
                   help="the field values at this time, seconds after load (default 0)")
    p.add_argument("--json", action="store_true", help="print one JSON line instead of text")
    add_allow_outside(p)
    p.set_defaults(func=run)

