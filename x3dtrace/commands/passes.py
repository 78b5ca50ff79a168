"""Writing a render pass from the command line (render --pass, probe --pass)."""

from __future__ import annotations

from pathlib import Path

from x3dtrace.diagnostics.passes import check_kind, render_passes, save_arrays, save_pass


def write_pass(scene, args) -> list[Path]:
    """Render and save pass ``args.pass_kind`` for a command line; return the paths.

    Reads ``args.pass_kind``, ``args.output`` (the PNG; default
    ``SCENE_KIND.png`` in the current folder), ``args.size``, ``args.time``,
    ``args.spp`` (color only) and the shared scene options
    (:func:`x3dtrace.commands.options.render_kwargs`).
    """
    from x3dtrace.commands.options import render_kwargs

    kind = args.pass_kind
    check_kind(kind)
    width, height = args.size
    out = args.output or f"{Path(args.scene).stem}_{kind}.png"
    options = render_kwargs(args)
    if kind == "color":
        image = scene.render_result(width, height, spp=getattr(args, "spp", 1), time=args.time,
                                    **options).color
        return save_arrays(kind, image, None, out)
    return save_pass(render_passes(scene, width, height, args.time, **options), kind, out)
