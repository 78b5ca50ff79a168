"""``x3dtrace render SCENE -o out.png``: one still image."""

from __future__ import annotations

from x3dtrace.commands.options import add_scene_options, load_scene, render_kwargs


def run(args) -> int:
    from x3dtrace.output.image import save_png

    scene = load_scene(args)
    if args.pass_kind != "color":
        from x3dtrace.commands.passes import write_pass
        for path in write_pass(scene, args):
            print(path)
        return 0
    width, height = args.size
    result = scene.render_result(width, height, spp=args.spp, time=args.time,
                                 **render_kwargs(args))
    out = args.output or args.scene.with_suffix(".png").name
    save_png(result.color, out, alpha=result.alpha if args.alpha else None)
    print(f"{out}: {width}x{height}, spp {args.spp}, t = {args.time:g} s, "
          f"{result.frame.mesh.n_triangles} triangles, {result.timings['total']:.2f} s")
    return 0


def add_parser(sub) -> None:
    p = sub.add_parser("render", help="render a still image")
    add_scene_options(p)
    p.add_argument("-o", "--output", help="PNG file (default: SCENE name with .png)")
    p.add_argument("--time", type=float, default=0.0, help="seconds after load (default 0)")
    p.add_argument("--alpha", action="store_true",
                   help="write RGBA, transparent where no surface is hit")
    p.add_argument("--pass", dest="pass_kind", default="color",
                   choices=("color", "normal", "depth", "position", "id", "uv"),
                   help="what to write: the colour image (default), or a pass as PNG plus "
                        ".npy with the exact values (normal = (N+1)/2, depth, position, id, uv)")
    p.set_defaults(func=run)
