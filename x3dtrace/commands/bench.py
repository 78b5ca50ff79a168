"""``x3dtrace bench SCENE --size WxH``: stage timings and the ratio to a bare cast."""

from __future__ import annotations

import json

from x3dtrace.commands.options import (
    add_scene_options,
    add_time,
    check_scene_args,
    load_scene,
    render_kwargs,
)
from x3dtrace.options import bounded_int

#: Most renders ``--repeats`` may ask for (a huge count would run for ever).
MAX_REPEATS = 1000


def run(args) -> int:
    from x3dtrace.diagnostics.bench import bench

    check_scene_args(args)                         # before the scene is read
    scene = load_scene(args)
    result = bench(scene, *args.size, spp=args.spp, repeats=args.repeats, time_s=args.time,
                   **render_kwargs(args))
    if args.json:
        print(json.dumps(result))
        return 0
    st = result["stages_s"]
    print(f"{result['scene']}: {args.size[0]}x{args.size[1]}, spp {args.spp}, "
          f"{result['triangles']} triangles, median of {args.repeats}")
    for key in ("evaluate", "flatten", "build", "rays", "cast", "shade"):
        print(f"  {key:9s} {1000 * st[key]:9.1f} ms" + ("  (summed over threads)"
                                                         if key in ("rays", "cast", "shade")
                                                         else ""))
    print(f"  render    {1000 * st['total']:9.1f} ms wall   write {1000 * result['write_s']:.1f} ms")
    print(f"  bare cast {1000 * result['bare_cast_s']:9.1f} ms   bare build "
          f"{1000 * result['bare_build_s']:.1f} ms")
    print(f"  render / bare cast = {result['render_over_bare_cast']:.2f}   "
          f"{result['rays_per_s'] / 1e6:.1f} Mrays/s (bare {result['bare_rays_per_s'] / 1e6:.1f})")
    for shape in result["shapes"]:
        if shape["segments"]:
            print(f"  {shape['path']}: {shape['geometry']} {shape['segments']} segments, "
                  f"{shape['triangles']} triangles")
    return 0


def add_parser(sub) -> None:
    p = sub.add_parser("bench", help="time each stage against a bare embreex cast",
                       description="Render the loaded SCENE --repeats times and print the "
                                   "median time of each stage (evaluate, flatten, build, "
                                   "rays, cast, shade) and of writing the PNG, beside a bare "
                                   "embreex build and cast of the same rays.")
    add_scene_options(p, spp_default=1, size_default=(1024, 1024))
    add_time(p)
    p.add_argument("--repeats", type=bounded_int(1, MAX_REPEATS), default=5,
                   help=f"renders to time, 1 to {MAX_REPEATS}; the median is reported "
                        "(default 5)")
    p.add_argument("--json", action="store_true", help="print the figures as one JSON line")
    p.set_defaults(func=run)
