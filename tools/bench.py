#!/usr/bin/env python3
"""The speed acceptance: x3dtrace.diagnostics.bench.bench on three scenes at 1024², spp 1, one light.

    python tools/bench.py [--runs 3] [--repeats 5] [--size 1024x1024] [--json]

Scenes: scenes/cube.x3d (12 triangles), scenes/bench/sphere20k.x3d with
tessellation 144 (20,448 triangles), and a bumpy torus of exactly 1,000,000
triangles written as an IndexedFaceSet into a temporary folder (never into the
repository).  For each: render ÷ bare embreex cast of the same primary rays
(target ≤ 1.6), and for the mesh (build + render) ÷ (bare build + cast) (target
≤ 3), with its load (XML parse and field conversion) timed apart.  Each
figure is the median of ``--repeats`` inside x3dtrace.diagnostics.bench (warm renders: the
Scene reuses an unchanged frame's Embree scene), and build + render is a cold
render of a fresh Scene of the parsed graph, each render paired with a bare
cast (or build + cast) right after it and the ratio taken per pair; ``--runs`` repeats
the whole measurement and reports the median of the runs, because the machine
may be shared (the load average is printed with the figures).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import x3dtrace  # noqa: E402
from x3dtrace.diagnostics.bench import bench
from x3dtrace.render import sample_offsets
from x3dtrace.scene import Scene
from x3dtrace.trace import accel

RENDER_TARGET = 1.6
MESH_TARGET = 3.0


def torus_x3d(around: int = 1000, tube: int = 500) -> str:
    """A bumpy torus IndexedFaceSet: around × tube quads, 2·around·tube triangles
    (1,000,000 by default), smooth normals from creaseAngle, one DirectionalLight."""
    u = np.arange(around) * (2 * np.pi / around)
    v = np.arange(tube) * (2 * np.pi / tube)
    uu, vv = np.meshgrid(u, v, indexing="ij")
    r = 0.55 * (1 + 0.06 * np.sin(9 * uu) * np.sin(7 * vv))     # bumps on the tube
    x = (1.2 + r * np.cos(vv)) * np.cos(uu)
    y = r * np.sin(vv)
    z = (1.2 + r * np.cos(vv)) * np.sin(uu)
    points = np.stack([x, y, z], axis=-1).reshape(-1, 3)
    i, j = np.meshgrid(np.arange(around), np.arange(tube), indexing="ij")
    a = i * tube + j
    b = ((i + 1) % around) * tube + j
    c = ((i + 1) % around) * tube + (j + 1) % tube
    d = i * tube + (j + 1) % tube
    minus = np.full(a.size, -1)
    tris = np.concatenate([np.stack([a.ravel(), d.ravel(), c.ravel(), minus], 1),
                           np.stack([a.ravel(), c.ravel(), b.ravel(), minus], 1)])
    point_text = " ".join(f"{p:.5f}" for p in points.ravel())
    index_text = " ".join(map(str, tris.ravel()))
    return f"""<?xml version="1.0" encoding="UTF-8"?>
<X3D version="3.3">
  <Scene>
    <Viewpoint position="0 2.6 3.4" orientation="1 0 0 -0.65"/>
    <NavigationInfo headlight="false"/>
    <DirectionalLight direction="-0.3 -0.8 -0.5"/>
    <Shape>
      <Appearance><Material diffuseColor="0.8 0.6 0.3" specularColor="0.3 0.3 0.3"
                            shininess="0.3"/></Appearance>
      <IndexedFaceSet creaseAngle="1.6" coordIndex="{index_text}">
        <Coordinate point="{point_text}"/>
      </IndexedFaceSet>
    </Shape>
  </Scene>
</X3D>
"""


def run_once(size, repeats, tmp: Path, log=print) -> dict:
    w, h = size
    out = {}
    jobs = [("cube", ROOT / "scenes" / "cube.x3d", {}),
            ("sphere20k", ROOT / "scenes" / "bench" / "sphere20k.x3d", {"tessellation": 144})]
    for name, path, options in jobs:
        out[name] = bench(path, w, h, spp=1, repeats=repeats, **options)
        log(summary(name, out[name]))
    mesh_path = tmp / "torus1m.x3d"
    if not mesh_path.exists():
        t0 = time.perf_counter()
        mesh_path.write_text(torus_x3d())
        log(f"  (wrote {mesh_path.stat().st_size / 1e6:.0f} MB in "
            f"{time.perf_counter() - t0:.1f} s)")
    t0 = time.perf_counter()
    scene = x3dtrace.load(mesh_path)
    load_s = time.perf_counter() - t0
    result = bench(scene, w, h, spp=1, repeats=repeats)
    result["load_s"] = load_s
    result["file_mb"] = mesh_path.stat().st_size / 1e6
    # bench() times warm renders (the Scene keeps the frame and the Embree scene between
    # renders of an unchanged frame).  Build + render is a cold render: a fresh Scene of
    # the parsed graph, so IndexedFaceSet → triangles and normals, flatten, Embree build,
    # cast and shade are all paid.
    # Each cold render is followed by a bare build + cast of the same triangles and rays,
    # and the figure is the median of those pairs' ratios.
    cold, pairs = [], []
    for _ in range(max(1, repeats // 2)):
        fresh = Scene(scene.graph)
        t0 = time.perf_counter()
        r = fresh.render_result(w, h, spp=1)
        cold.append((time.perf_counter() - t0, r.timings))
        _, directions = r.frame.camera.primary_rows(0, h, w, h, sample_offsets(1))
        build, cast = accel.bare_cast(r.frame.mesh.positions - r.frame.camera.position,
                                      r.frame.mesh.triangles,
                                      np.ascontiguousarray(directions, dtype=np.float32))
        pairs.append(cold[-1][0] / (build + cast))
    cold_s = statistics.median(c[0] for c in cold)
    result["cold_render_s"] = cold_s
    result["cold_stages_s"] = {k: statistics.median(c[1][k] for c in cold) for k in cold[0][1]}
    result["cold_over_bare_build_and_cast"] = statistics.median(pairs)
    out["mesh1m"] = result
    log(summary("mesh1m", result))
    return out


def summary(name, r) -> str:
    st = r["stages_s"]
    text = (f"  {name:9s} {r['triangles']:>9,} tris  render {1000 * st['total']:7.1f} ms "
            f"(flatten {1000 * st['flatten']:.1f}, build {1000 * st['build']:.1f}, "
            f"trace {1000 * st['trace_wall']:.1f})  bare cast {1000 * r['bare_cast_s']:.1f} ms, "
            f"build {1000 * r['bare_build_s']:.1f} ms  render/cast "
            f"{r['render_over_bare_cast']:.2f}")
    if name == "mesh1m":
        cs = r["cold_stages_s"]
        text += (f"\n            cold render {1000 * r['cold_render_s']:.0f} ms (flatten "
                 f"{1000 * cs['flatten']:.0f}, build {1000 * cs['build']:.0f}, trace "
                 f"{1000 * cs['trace_wall']:.0f})  (build+render)/(bare build+cast) "
                 f"{r['cold_over_bare_build_and_cast']:.2f}  load {r['load_s']:.1f} s "
                 f"({r['file_mb']:.0f} MB)")
    return text


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--size", default="1024x1024")
    ap.add_argument("--repeats", type=int, default=5, help="repetitions inside each bench")
    ap.add_argument("--runs", type=int, default=1, help="whole measurements; medians reported")
    ap.add_argument("--json", action="store_true", help="print every figure as JSON")
    args = ap.parse_args(argv)
    size = tuple(int(v) for v in args.size.lower().split("x"))
    log = (lambda *a, **k: print(*a, file=sys.stderr, **k)) if args.json else print
    runs = []
    with tempfile.TemporaryDirectory(prefix="x3dtrace-bench-") as tmp:
        for k in range(args.runs):
            log(f"run {k + 1}/{args.runs}, load average {os.getloadavg()[0]:.1f}")
            runs.append(run_once(size, args.repeats, Path(tmp), log))
    med = lambda values: float(statistics.median(values))  # noqa: E731
    figures = {name: {"render_over_bare_cast": med(r[name]["render_over_bare_cast"]
                                                   for r in runs),
                      "render_s": med(r[name]["stages_s"]["total"] for r in runs),
                      "bare_cast_s": med(r[name]["bare_cast_s"] for r in runs),
                      "bare_build_s": med(r[name]["bare_build_s"] for r in runs),
                      "triangles": runs[0][name]["triangles"]}
               for name in runs[0]}
    mesh = figures["mesh1m"]
    mesh["build_and_render_over_bare_build_and_cast"] = med(
        r["mesh1m"]["cold_over_bare_build_and_cast"] for r in runs)
    mesh["cold_render_s"] = med(r["mesh1m"]["cold_render_s"] for r in runs)
    mesh["load_s"] = med(r["mesh1m"]["load_s"] for r in runs)
    checks = {f"{name} render/bare cast ≤ {RENDER_TARGET}":
              figures[name]["render_over_bare_cast"] <= RENDER_TARGET for name in figures}
    checks[f"mesh1m (build+render)/(bare build+cast) ≤ {MESH_TARGET}"] = \
        mesh["build_and_render_over_bare_build_and_cast"] <= MESH_TARGET
    report = {"size": list(size), "spp": 1, "runs": args.runs, "repeats": args.repeats,
              "load_average": list(os.getloadavg()), "medians": figures, "checks": checks,
              "all_runs": runs}
    if args.json:
        print(json.dumps(report, indent=1, default=float))
    else:
        print(f"medians of {args.runs} run(s), {size[0]}x{size[1]}, spp 1 "
              f"(load average now {os.getloadavg()[0]:.1f}):")
        for name, f in figures.items():
            print(f"  {name:9s} render/bare cast {f['render_over_bare_cast']:.2f}  "
                  f"({1000 * f['render_s']:.1f} / {1000 * f['bare_cast_s']:.1f} ms)")
        print(f"  mesh1m    (build+render)/(bare build+cast) "
              f"{mesh['build_and_render_over_bare_build_and_cast']:.2f}  "
              f"({1000 * mesh['cold_render_s']:.0f} / "
              f"{1000 * (mesh['bare_build_s'] + mesh['bare_cast_s']):.0f} ms), load "
              f"{mesh['load_s']:.1f} s (apart)")
        for text, ok in checks.items():
            print(f"  {'PASS' if ok else 'FAIL'}  {text}")
    return 0 if all(checks.values()) else 1


if __name__ == "__main__":
    sys.exit(main())
