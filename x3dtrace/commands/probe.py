"""``x3dtrace probe SCENE``: why a pixel has its colour, a field's value at t, render passes.

    x3dtrace probe SCENE --pixel X Y [--size WxH] [--time T] [--viewpoint V] [--json]
    x3dtrace probe SCENE --field DEF.field [--time T] [--json]
    x3dtrace probe SCENE --pass KIND -o FILE.png [--size WxH] [--time T]

Every scene option of ``render`` applies (--viewpoint, --camera-position, --shadows …);
--spp defaults to 1 here, since --pixel follows the pixel's centre ray (spp applies to
--pass color only).
"""

from __future__ import annotations

import json

from x3dtrace.commands.options import (
    add_scene_options,
    add_time,
    check_scene_args,
    load_scene,
    render_kwargs,
    report_output,
)
from x3dtrace.options import bounded_int


def run(args) -> int:
    from x3dtrace.model.errors import X3DError

    if args.output is not None and args.pass_kind is None:
        raise X3DError("-o/--output goes with --pass (probe --pixel and --field print)")
    if args.field is None:
        check_scene_args(args)                     # before the scene is read
    scene = load_scene(args)
    if args.pass_kind is not None:
        return _run_pass(scene, args)
    if args.field is not None:
        from x3dtrace.diagnostics.fields import probe_field

        probe = probe_field(scene, args.field, args.time, seed_splines=args.seed_splines)
    else:
        from x3dtrace.diagnostics.probe import probe_pixel

        width, height = args.size
        x, y = args.pixel
        probe = probe_pixel(scene, x, y, width, height, args.time, spp=args.spp,
                            **render_kwargs(args))
    if args.json:
        print(json.dumps(probe.as_dict(), allow_nan=False))
    else:
        print(probe.text(), end="")
    return 0


def _run_pass(scene, args) -> int:
    import time

    from x3dtrace.commands.passes import write_pass

    start = time.perf_counter()
    paths = write_pass(scene, args)
    width, height = args.size
    report_output(args, f"{args.pass_kind} pass, {width}x{height}, t = {args.time:g} s: "
                  + ", ".join(str(p) for p in paths), paths[0] if paths else None,
                  scene=args.scene, time=args.time, size=args.size,
                  spp=args.spp if args.pass_kind == "color" else 1,
                  seconds=time.perf_counter() - start, **{"pass": args.pass_kind},
                  files=[str(p) for p in paths])
    return 0


#: passes.KINDS, spelt here so that building the parser imports no renderer
#: (tests/unit/diagnostics/test_passes.py holds the two equal).
KINDS = ("color", "normal", "depth", "position", "id", "uv")


def add_parser(sub) -> None:
    p = sub.add_parser(
        "probe", help="explain one pixel's colour term by term, read a field at time T, "
                      "or write a render pass",
        description="Probe a scene: --pixel X Y prints what the pixel's centre ray hit and "
                    "every term of the lighting equation; --field DEF.field prints a field's "
                    "value after the events at --time; --pass KIND writes a render pass as "
                    "FILE.png and FILE.npy.")
    add_scene_options(p, spp_default=1)
    what = p.add_mutually_exclusive_group(required=True)
    what.add_argument("--pixel", nargs=2, type=bounded_int(0), metavar=("X", "Y"),
                      help="pixel column and row, (0, 0) top-left")
    what.add_argument("--field", metavar="DEF.field",
                      help="a field (or event) of a DEF-named node, e.g. esfera.translation")
    what.add_argument("--pass", dest="pass_kind", choices=KINDS,
                      help="write this render pass (needs -o FILE.png or writes SCENE_KIND.png)")
    add_time(p)
    p.add_argument("--json", action="store_true", help="print JSON instead of text (one line)")
    p.add_argument("-o", "--output", metavar="FILE.png",
                   help="with --pass: the picture; the exact values go to FILE.npy")
    p.set_defaults(func=run)
