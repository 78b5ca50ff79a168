"""Writing a render pass from the command line (render --pass, probe --pass)."""

from __future__ import annotations

from pathlib import Path

from x3dtrace.diagnostics.passes import (
    check_kind,
    pass_paths,
    render_passes,
    save_arrays,
    save_pass,
)

#: Bytes per pixel of the geometric passes and of writing one: the planes of
#: :class:`~x3dtrace.diagnostics.passes.Passes` (78: hit, normal, depth, position, id, uv
#: and its mask) and the picture made from one (measured up to 195 in all, writing the id
#: pass of a 1024² frame), charged to the memory budget before any is allocated.
PASS_BYTES_PER_PIXEL = 256


def write_pass(scene, args) -> list[Path]:
    """Render and save pass ``args.pass_kind`` for a command line; return the paths.

    Reads ``args.pass_kind``, ``args.output`` (the PNG; default
    ``SCENE_KIND.png`` in the current folder), ``args.size``, ``args.time``,
    ``args.spp`` (color only) and the shared scene options
    (:func:`x3dtrace.commands.options.render_kwargs`).  Every file it would write is
    checked first (:func:`x3dtrace.output.image.check_output_path`): none may be the
    scene or a file it reads; and the passes' planes are charged to the memory budget
    (``--max-memory``) with the render's before any is allocated.
    """
    from x3dtrace.commands.options import render_kwargs
    from x3dtrace.model import memory
    from x3dtrace.output.image import check_output_path
    from x3dtrace.render import RAY_BYTES, RenderOptions, check_size, rays_in_flight

    kind = args.pass_kind
    check_kind(kind)
    width, height = args.size
    out = args.output or f"{Path(args.scene).stem}_{kind}.png"
    options = render_kwargs(args)
    protected = scene.files()
    for path in pass_paths(out, kind):
        check_output_path(path, protected)
    if kind == "color":
        image = scene.render_result(width, height, spp=getattr(args, "spp", 1), time=args.time,
                                    **options).color
        return save_arrays(kind, image, None, out)
    check_size(width, height, 1)
    opts = RenderOptions(**options)
    with memory.budget(opts.max_memory_bytes) as budget:
        budget.charge("planes", width * height * PASS_BYTES_PER_PIXEL
                      + rays_in_flight(width, height, 1, opts) * RAY_BYTES,
                      f"the {kind} pass of a {width}x{height} image (its planes and rays)")
        return save_pass(render_passes(scene, width, height, args.time, **options), kind, out)
