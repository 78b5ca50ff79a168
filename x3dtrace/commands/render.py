"""``x3dtrace render SCENE… [-o out.png | -o 'out/{stem}.png']``: still images.

One scene: ``-o`` is the file (default: the scene's name with .png).  Several:
``-o`` is a pattern with ``{stem}``, ``{name}`` or ``{index}``, or is left out
(each scene's own name with .png); they render one after the other in this
process (:func:`x3dtrace.output.stills.render_many`).  A scene that fails prints
one line, ``error: SCENE: message``, and the others still render; the exit status
is 0 when every scene was written, 2 when one failed (or, before any renders, when
the output names clash).

Nothing of the renderer is imported until the command runs.
"""

from __future__ import annotations

import sys

from x3dtrace.commands.options import add_scene_options, render_kwargs

#: The exit status when a scene failed (the CLI's usual one for bad input).
EXIT_FAILED = 2


def _report(result, line: str) -> None:
    if result.ok:
        print(line)
    else:
        print(f"error: {result.error}", file=sys.stderr)


def run(args) -> int:
    if args.pass_kind != "color":
        return _run_passes(args)
    from x3dtrace.output.stills import render_many

    width, height = args.size

    def report(result) -> None:
        _report(result, f"{result.output}: {width}x{height}, spp {args.spp}, t = "
                        f"{args.time:g} s, {result.triangles} triangles, "
                        f"{result.seconds:.2f} s")

    results = render_many(args.scenes, args.output, width, height, spp=args.spp,
                          time=args.time, alpha=args.alpha, allow_outside=args.allow_outside,
                          on_result=report, **render_kwargs(args))
    return 0 if all(r.ok for r in results) else EXIT_FAILED


def _run_passes(args) -> int:
    """``--pass KIND``: each scene's pass as PNG plus .npy (default ``STEM_KIND.png``)."""
    import argparse

    from x3dtrace.commands.passes import write_pass
    from x3dtrace.output.stills import StillResult, each_scene, output_paths
    from x3dtrace.render import check_size
    from x3dtrace.scene import load

    outputs = output_paths(args.scenes, args.output, default=f"{{stem}}_{args.pass_kind}.png")
    check_size(*args.size, 1)                      # a bad --size fails once, here

    def work(scene, out) -> StillResult:
        loaded = load(scene, allow_outside=args.allow_outside)
        files = write_pass(loaded, argparse.Namespace(**{**vars(args), "scene": scene,
                                                         "output": str(out)}))
        return StillResult(scene, out, None, tuple(files))

    def report(result) -> None:
        _report(result, "\n".join(str(p) for p in result.files))

    results = each_scene(args.scenes, outputs, work, report)
    return 0 if all(r.ok for r in results) else EXIT_FAILED


def add_parser(sub) -> None:
    p = sub.add_parser(
        "render", help="render still images, one or many scenes",
        description="Render each SCENE to a PNG. With several scenes, -o is a pattern with "
                    "{stem} (the scene's file name without suffix), {name} (with it) or "
                    "{index} (its position from 0, e.g. {index:03d}), or is left out. A scene "
                    "that fails prints one error line and the others still render; exit "
                    "status 2 if any failed. Two scenes that would write the same file are "
                    "an error before anything renders.")
    add_scene_options(p, many=True)
    p.add_argument("-o", "--output",
                   help="PNG file (default: SCENE name with .png); with several scenes a "
                        "pattern such as 'out/{stem}.png'")
    p.add_argument("--time", type=float, default=0.0, help="seconds after load (default 0)")
    p.add_argument("--alpha", action="store_true",
                   help="write RGBA, transparent where no surface is hit")
    p.add_argument("--pass", dest="pass_kind", default="color",
                   choices=("color", "normal", "depth", "position", "id", "uv"),
                   help="what to write: the colour image (default), or a pass as PNG plus "
                        ".npy with the exact values (normal = (N+1)/2, depth, position, id, uv)")
    p.set_defaults(func=run)
