"""``x3dtrace compare A B``: how far apart two images are, with an exit status to grade by.

    x3dtrace compare A.png B.png [--tolerance N] [--max-fraction F] [--diff heat.png] [--json]
    x3dtrace compare SCENE.x3d B.png [--time T] [any scene option of render] [--side-by-side S.png]

A scene as A is rendered at B's size with the scene options ``render`` takes (the
same flags, generated from :class:`~x3dtrace.options.RenderOptions`, with the same
defaults: --spp 4), so ``render S -o r.png …`` then ``compare S r.png …`` with the
same options passes by construction; it is compared with
:func:`x3dtrace.diagnostics.compare.compare_scene`, the function behind
``tools/compare_refs.py``, so the figures are that tool's.  Exit status: 0 when
the fraction of pixels whose worst channel differs by more than --tolerance
levels is at most --max-fraction, 1 when it is more, 2 on bad input.  With -q
nothing is printed (the exit status says it); with --json one JSON line.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from x3dtrace.commands.options import (
    RENDER_SPP,
    SCENE_HELP,
    WARNINGS,
    add_scene_group,
    add_time,
    check_scene_args,
    render_kwargs,
)

#: :data:`x3dtrace.loader.xml.SCENE_SUFFIXES`, spelt here so that comparing two images
#: imports no loader (tests/unit/commands/test_light_commands.py holds the two equal).
SCENE_SUFFIXES = (".x3d", ".x3dv", ".wrl", ".x3dz", ".x3dvz", ".wrz", ".gz")


def _levels(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a whole number of levels") from None
    if not 0 <= value <= 255:
        raise argparse.ArgumentTypeError(f"must be 0 to 255 levels, not {value}")
    return value


def _fraction(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not 0.0 <= value <= 1.0:
        raise argparse.ArgumentTypeError(f"must be a fraction from 0 to 1, not {value:g}")
    return value


def _errors_dict(e) -> dict:
    return {"pixels": e.pixels, "max_abs": e.max_abs, "mean_abs": e.mean_abs,
            "fraction_over": e.fraction_over, "fraction_within": e.fraction_within,
            "pixels_over": round(e.fraction_over * e.pixels), "psnr": e.psnr}


def _row(name: str, e) -> str:
    psnr = "inf" if e.psnr == float("inf") else f"{e.psnr:.2f}"
    return (f"{name:<18} {e.pixels:>8} {e.max_abs:>5} {e.mean_abs:>9.4g} "
            f"{100 * e.fraction_over:>9.3f} % {psnr:>8}")


def run(args) -> int:
    from x3dtrace.diagnostics.compare import (
        charge_comparison,
        check_image_name,
        check_input,
        compare_images,
        compare_scene,
        load_image,
        write_heatmap,
        write_side_by_side,
    )
    from x3dtrace.model import memory
    from x3dtrace.model.errors import X3DError
    from x3dtrace.output.image import check_output_path

    a_path, b_path = Path(args.a), Path(args.b)
    if args.side_by_side:
        check_image_name(args.side_by_side)             # a bad suffix fails before any work
    if b_path.suffix.lower() in SCENE_SUFFIXES:
        raise X3DError(f"B must be an image, not a scene ({b_path}); put the scene first")
    scene_mode = a_path.suffix.lower() in SCENE_SUFFIXES
    if not scene_mode and args.region != "whole":
        raise X3DError("--region flat needs a scene as A (it splits pixels by what the "
                       "scene's rays hit)")
    # Both inputs are sized from their headers before either is decoded.
    header = check_input(b_path)
    if not scene_mode:
        check_input(a_path)
    width, height = header.width, header.height
    if scene_mode:
        check_scene_args(args, (width, height))     # before the scene is read
    report = {"a": str(a_path), "b": str(b_path), "mode": "scene" if scene_mode else "images",
              "size": [width, height], "tolerance": args.tolerance,
              "max_fraction": args.max_fraction, "region": args.region}
    with memory.budget(args.max_memory_bytes):
        charge_comparison(header)
        scene = None
        if scene_mode:                               # only now: the loader and the renderer
            from x3dtrace.scene import load

            scene = load(a_path, allow_outside=args.allow_outside)
        # The outputs may be neither input nor any file the scene reads.
        protected = [b_path] + (scene.files() if scene is not None else [a_path])
        for out in (args.diff, args.side_by_side):
            if out:
                check_output_path(out, protected)
        ref = load_image(b_path)
        if scene_mode:
            cmp = compare_scene(scene, b_path, time=args.time, tolerance=args.tolerance,
                                spp=args.spp, **render_kwargs(args))
            ours, judged = cmp.rendered, (cmp.flat if args.region == "flat" else cmp.whole)
            report.update(time=args.time, spp=args.spp, whole=_errors_dict(cmp.whole),
                          flat=_errors_dict(cmp.flat), curved=_errors_dict(cmp.curved),
                          coverage_mismatch=cmp.coverage_mismatch)
        else:
            ours = load_image(a_path)
            judged = compare_images(ours, ref, args.tolerance, names=(str(a_path), str(b_path)))
            report.update(whole=_errors_dict(judged))
        if args.diff:
            write_heatmap(ours, ref, args.diff)
        if args.side_by_side:
            write_side_by_side(ours, ref, args.side_by_side)
    passed = judged.fraction_over <= args.max_fraction
    status = 0 if passed else 1
    report.update(passed=passed, exit_status=status, diff=args.diff,
                  side_by_side=args.side_by_side, warnings=WARNINGS.take())
    if args.json:
        from x3dtrace.diagnostics.numbers import jsonable

        print(json.dumps(jsonable(report), allow_nan=False))
        return status
    if getattr(args, "quiet", False):
        return status
    if scene_mode:
        print(f"A  {a_path}: rendered at {width}x{height}, spp {args.spp}, t = {args.time:g} s")
    else:
        print(f"A  {a_path}")
    print(f"B  {b_path}: {width}x{height}")
    print(f"{'':<18} {'pixels':>8} {'max':>5} {'mean':>9} {'over ' + str(args.tolerance):>11} "
          f"{'PSNR dB':>8}")
    print(_row("whole image", cmp.whole if scene_mode else judged))
    if scene_mode:
        print(_row("meshes, Box faces", cmp.flat))
        print(_row("Sphere/Cone/Cyl.", cmp.curved))
        print(f"coverage mismatch  {100 * cmp.coverage_mismatch:.3f} % of pixels")
    if args.diff:
        print(f"heat map: {args.diff}")
    if args.side_by_side:
        print(f"side by side (A | B | heat map): {args.side_by_side}")
    verdict = "PASS" if passed else "FAIL"
    print(f"{verdict}: {100 * judged.fraction_over:.3f} % of {args.region} pixels over "
          f"{args.tolerance} levels (allowed {100 * args.max_fraction:g} %)")
    return status


def add_parser(sub) -> None:
    p = sub.add_parser(
        "compare", help="compare two images, or a scene with an image; exit 1 if too different",
        description="Max and mean absolute error, the fraction of pixels over --tolerance, "
                    "PSNR. A is a PNG or a scene, rendered at B's size with the scene options "
                    "render takes (same flags, same defaults: render S -o r.png then compare "
                    "S r.png passes); B is a PNG. Exit 0 if at most --max-fraction of the "
                    "pixels differ by more than --tolerance levels, 1 if more, 2 on bad input.")
    p.add_argument("a", metavar="A", help="image (PNG), or a scene to render: " + SCENE_HELP)
    p.add_argument("b", metavar="B", help="reference image (PNG)")
    p.add_argument("--tolerance", type=_levels, default=2,
                   help="levels (0-255) a pixel's worst channel may differ by (default 2)")
    p.add_argument("--max-fraction", type=_fraction, default=0.0,
                   help="fraction of pixels allowed over the tolerance (default 0: none)")
    p.add_argument("--region", choices=("whole", "flat"), default="whole",
                   help="pixels that decide the exit status: the whole image (default), or, "
                        "for a scene, meshes and Box faces covered by both images")
    p.add_argument("--diff", metavar="HEAT.png", help="write a heat map of the differences")
    p.add_argument("--side-by-side", metavar="OUT.png",
                   help="write A, B and the heat map side by side in one image")
    p.add_argument("--json", action="store_true", help="print the figures as one JSON line")
    add_time(p, "when A is a scene: seconds after load (default 0)")
    add_scene_group(p, spp_default=RENDER_SPP)
    p.set_defaults(func=run)
