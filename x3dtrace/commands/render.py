"""``x3dtrace render SCENE… [-o out.png | -o 'out/{stem}.png']``: still images.

One scene: ``-o`` is the file (default: the scene's name with .png).  Several:
``-o`` is a pattern with ``{stem}``, ``{name}`` or ``{index}``, or is left out
(each scene's own name with .png); they render one after the other in this
process (:func:`x3dtrace.output.stills.render_many`).  The suffix says the format
(.png, 16 bits with ``--bit-depth 16``; .jpg/.webp with ``--quality``; .tif 8 or 16
bits; .exr float32 linear, the ``exr`` extra); an unknown one, or none, is an error
before anything renders.  Every file carries the render's metadata
(:mod:`x3dtrace.output.metadata`).  A scene that fails prints
one line, ``error: SCENE: message``, and the others still render; the exit status
is 0 when every scene was written, 2 when one failed (or, before any renders, when
the output names clash).

Nothing of the renderer is imported until the command runs.
"""

from __future__ import annotations

import sys

from x3dtrace.commands.options import (
    add_scene_options,
    add_time,
    check_scene_args,
    render_kwargs,
    report_output,
)

#: The exit status when a scene failed (the CLI's usual one for bad input).
EXIT_FAILED = 2


def _report(args, result, line: str, **record) -> None:
    """One line per scene: ``line`` (or its JSON record with --json, nothing with -q), or
    the scene's error on stderr."""
    if result.ok:
        report_output(args, line, result.output, scene=result.scene, time=args.time,
                      size=args.size, **record)
    else:
        print(f"error: {result.error}", file=sys.stderr)


def run(args) -> int:
    check_scene_args(args)                         # sizes and ranges: once, before any scene
    if args.pass_kind != "color":
        return _run_passes(args)
    from x3dtrace.output.stills import render_many

    width, height = args.size

    def report(result) -> None:
        _report(args, result, f"{result.output}: {width}x{height}, spp {args.spp}, t = "
                              f"{args.time:g} s, {result.triangles} triangles, "
                              f"{result.seconds:.2f} s",
                spp=args.spp, seconds=result.seconds, triangles=result.triangles)

    results = render_many(args.scenes, args.output, width, height, spp=args.spp,
                          time=args.time, alpha=args.alpha, allow_outside=args.allow_outside,
                          bit_depth=args.bit_depth, quality=args.quality, on_result=report,
                          **render_kwargs(args))
    return 0 if all(r.ok for r in results) else EXIT_FAILED


def _run_passes(args) -> int:
    """``--pass KIND``: each scene's pass as a picture (the suffix's format; EXR: the
    values) plus .npy (default ``STEM_KIND.png``)."""
    from x3dtrace.diagnostics.passes import (
        MASKED,
        check_pass_output,
        pass_paths,
        render_passes,
        save_arrays,
        save_pass,
    )
    from x3dtrace.output.image import check_output_path
    from x3dtrace.output.metadata import render_metadata
    from x3dtrace.output.stills import StillResult, each_scene, output_paths
    from x3dtrace.render import check_size
    from x3dtrace.scene import load

    kind = args.pass_kind
    outputs = output_paths(args.scenes, args.output, default=f"{{stem}}_{kind}.png")
    specs = {out: check_pass_output(out, kind, args.bit_depth, args.quality)
             for out in outputs}                   # bad formats fail once, here
    check_size(*args.size, 1)                      # a bad --size fails once, here
    width, height = args.size
    options = render_kwargs(args)
    spp = args.spp if kind == "color" else 1

    def work(scene, out) -> StillResult:
        loaded = load(scene, allow_outside=args.allow_outside)
        for path in pass_paths(out, kind):         # never over a file the scene reads
            check_output_path(path, loaded.files())
        output = {"bit_depth": args.bit_depth, "quality": args.quality,
                  "metadata": render_metadata(loaded, width, height, spp=spp, time=args.time,
                                              options=options, spec=specs[out],
                                              alpha=kind in MASKED, kind=kind)}
        if kind == "color":
            image = loaded.render_result(width, height, spp=spp, time=args.time,
                                         **options).color
            files = save_arrays(kind, image, None, out, **output)
        else:
            files = save_pass(render_passes(loaded, width, height, args.time, **options),
                              kind, out, **output)
        return StillResult(scene, out, None, tuple(files))

    def report(result) -> None:
        _report(args, result, "\n".join(str(p) for p in result.files),
                spp=args.spp if args.pass_kind == "color" else 1, files=[str(p) for p in
                                                                        result.files],
                **{"pass": args.pass_kind})

    results = each_scene(args.scenes, outputs, work, report)
    return 0 if all(r.ok for r in results) else EXIT_FAILED


def _bit_depth(text: str) -> int:
    import argparse

    if text not in ("8", "16", "32"):
        raise argparse.ArgumentTypeError(f"bit depth 8, 16 or 32, not {text!r}")
    return int(text)


def _quality(text: str) -> int:
    import argparse

    try:
        value = int(text)
    except ValueError:
        value = 0
    if not 1 <= value <= 100:
        raise argparse.ArgumentTypeError(f"a whole number from 1 to 100, not {text!r}")
    return value


def add_format_options(p) -> None:
    """--bit-depth and --quality: how a still or frame file is encoded (render, animate)."""
    p.add_argument("--bit-depth", type=_bit_depth, default=None, metavar="{8,16,32}",
                   help="bits per channel: .png and .tif 8 (default) or 16; .exr 32 "
                        "(float, default) or 16 (half); JPEG and WebP hold 8")
    p.add_argument("--quality", type=_quality, default=None, metavar="1-100",
                   help="JPEG and WebP quality (default 90; for an animated .webp, makes it "
                        "lossy instead of lossless)")


def add_parser(sub) -> None:
    p = sub.add_parser(
        "render", help="render still images, one or many scenes",
        description="Render each SCENE to an image in the format its output suffix names "
                    "(.png, .jpg, .webp, .tif, .exr). With several scenes, -o is a pattern with "
                    "{stem} (the scene's file name without suffix), {name} (with it) or "
                    "{index} (its position from 0, e.g. {index:03d}), or is left out. A scene "
                    "that fails prints one error line and the others still render; exit "
                    "status 2 if any failed. Two scenes that would write the same file are "
                    "an error before anything renders.")
    add_scene_options(p, many=True)
    p.add_argument("-o", "--output",
                   help="image file; its suffix says the format: .png, .jpg/.jpeg, .webp, "
                        ".tif/.tiff, .exr (needs x3dtrace[exr]) (default: SCENE name with "
                        ".png); with several scenes a pattern such as 'out/{stem}.png'")
    add_format_options(p)
    add_time(p)
    p.add_argument("--alpha", action="store_true",
                   help="write RGBA, transparent where no surface is hit")
    p.add_argument("--pass", dest="pass_kind", default="color",
                   choices=("color", "normal", "depth", "position", "id", "uv"),
                   help="what to write: the colour image (default), or a pass as a picture "
                        "(.exr: its values) plus .npy with the exact values (normal = "
                        "(N+1)/2, depth, position, id, uv)")
    p.set_defaults(func=run)
