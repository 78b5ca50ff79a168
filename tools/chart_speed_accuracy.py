#!/usr/bin/env python3
"""Speed against accuracy: render primitive scenes by several methods and measure
each against the analytic reference (x3dtrace.diagnostics.analytic).

    python tools/chart_speed_accuracy.py --out docs/            # 3–4 minutes
    python tools/chart_speed_accuracy.py --out /tmp/q --quick   # no acceptance-2 sweep
    python tools/chart_speed_accuracy.py --write-scenes         # rewrite spheres_sizes.x3d

Writes ``speed_accuracy.png`` (matplotlib, Agg) and ``speed_accuracy.md`` (the
same numbers as tables) into ``--out``.  matplotlib is the ``chart`` extra
(``pip install -e '.[chart]'``), not a dependency of x3dtrace; without it the
tool stops before measuring anything.  Methods: fixed tessellation levels,
the adaptive rule (default and 0.1 px silhouette tolerance), 4 and 16 samples
per pixel, and flat against interpolated normals.  Time is the median wall
time of a cold ``Scene.render_result`` (a fresh Scene each run: tessellation,
flatten, Embree build, cast, shade) over ``--repeats`` runs after a warm-up.
Errors are in 8-bit levels against the analytic image of the *same* samples
(see the md for why), with silhouettes (coverage) apart from shading.  A
second part sweeps every fixed level on scenes/bench/spheres_sizes.x3d at
2048x1024 for acceptance 2.
"""

from __future__ import annotations

import argparse
import math
import os
import platform
import statistics
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import x3dtrace  # noqa: E402
from x3dtrace.diagnostics import metrics
from x3dtrace.diagnostics.analytic import render_analytic
from x3dtrace.scene import Scene

BENCH = ROOT / "scenes" / "bench"
#: (file, width, height) of the scenes charted.
SCENES = [("primitives.x3d", 512, 512), ("spheres_sizes.x3d", 1024, 512)]
FIXED = (8, 16, 32, 64, 128, 256)
FLAT = (16, 32, 64, 128, 256)
#: Acceptance 2: the spheres scene at full size, and its budget.
ACCEPT_SIZE = (2048, 1024)
ACCEPT_BUDGET = 1e-3
ACCEPT_TOLERANCES = (0.5, 0.25, 0.15, 0.1)


def methods():
    """(label, family, render options) of every method charted."""
    out = [(f"fixed {n}", "fixed", {"tessellation": n}) for n in FIXED]
    out += [("adaptive", "adaptive", {}),
            ("adaptive 0.1 px", "adaptive 0.1 px", {"tolerance_px": 0.1}),
            ("adaptive spp 4", "adaptive + spp", {"spp": 4}),
            ("adaptive spp 16", "adaptive + spp", {"spp": 16})]
    out += [(f"flat {n}", "flat normals", {"tessellation": n, "flat_normals": True})
            for n in FLAT]
    out += [("flat adaptive", "flat adaptive", {"flat_normals": True})]
    return out


def timed_render(scene, w, h, repeats, **options):
    """(result, median seconds) of cold renders: each on a fresh Scene of the parsed
    graph, so tessellation, flatten and the Embree build are paid every time (a Scene
    keeps an unchanged frame's triangles and Embree scene between renders)."""
    scene.render_result(w, h, **options)                          # numba compiled, files read
    times = []
    for _ in range(repeats):
        fresh = Scene(scene.graph)
        t0 = time.perf_counter()
        result = fresh.render_result(w, h, **options)
        times.append(time.perf_counter() - t0)
    return result, statistics.median(times)


def shape_ids(result):
    tri = result.tri
    return np.where(tri >= 0, result.frame.mesh.tri_shape[np.maximum(tri, 0)], -1)


def measure_scene(path: Path, w: int, h: int, repeats: int, log=print):
    scene = x3dtrace.load(path)
    refs = {}
    rows = []
    for label, family, options in methods():
        spp = options.get("spp", 1)
        if spp not in refs:
            refs[spp] = render_analytic(scene, w, h, spp=spp)
        ref = refs[spp]
        result, seconds = timed_render(scene, w, h, repeats, **options)
        ours8, ref8 = x3dtrace.to_8bit(result.color), x3dtrace.to_8bit(ref.color)
        e = metrics.split_errors(ours8, result.alpha, ref8, ref.coverage, tolerance=1,
                                 our_id=shape_ids(result), ref_id=ref.shape)
        row = dict(label=label, family=family, spp=spp, seconds=seconds,
                   triangles=result.frame.mesh.n_triangles,
                   segments=sorted({s.segments for s in result.frame.shapes if s.segments}),
                   whole_mean=e.whole.mean_abs, whole_over=e.whole.fraction_over,
                   psnr=e.whole.psnr, shading_mean=e.shading.mean_abs,
                   shading_over=e.shading.fraction_over, shading_max=e.shading.max_abs,
                   coverage=e.coverage_mismatch)
        if spp > 1 or label == "adaptive":
            # Against a 64-sample reference (≈ the pixel's area average): what spp buys.
            if 64 not in refs:
                refs[64] = render_analytic(scene, w, h, spp=64)
            e64 = metrics.image_errors(ours8, x3dtrace.to_8bit(refs[64].color), tolerance=1)
            row["vs64_mean"], row["vs64_over"] = e64.mean_abs, e64.fraction_over
        rows.append(row)
        log(f"  {label:17s} {seconds * 1000:8.1f} ms  {row['triangles']:7d} tris  "
            f"mean {row['whole_mean']:.3f}  shading >1 {100 * row['shading_over']:.2f} %  "
            f"coverage {100 * row['coverage']:.3f} %")
    return rows


def acceptance_sweep(log=print):
    """Coverage mismatch of every fixed level and of the adaptive rule, spheres scene."""
    w, h = ACCEPT_SIZE
    scene = x3dtrace.load(BENCH / "spheres_sizes.x3d")
    covered = render_analytic(scene, w, h).coverage > 0

    def run(**options):
        r = scene.render_result(w, h, **options)
        return (r.frame.mesh.n_triangles, float(np.mean((r.alpha > 0) != covered)),
                [s.segments for s in r.frame.shapes])

    fixed = {}
    for n in list(range(8, 64, 4)) + list(range(64, 257, 2)):
        fixed[n] = run(tessellation=n)[:2]
    adaptive = []
    for tol in ACCEPT_TOLERANCES:
        triangles, mismatch, segments = run(tolerance_px=tol)
        matching = [n for n in sorted(fixed) if fixed[n][1] <= mismatch]
        n0 = matching[0] if matching else None
        adaptive.append(dict(tolerance=tol, triangles=triangles, mismatch=mismatch,
                             segments=segments, fixed_level=n0,
                             fixed_triangles=fixed[n0][0] if n0 else None))
        log(f"  adaptive {tol} px: {triangles} triangles, {100 * mismatch:.4f} %, first "
            f"matching fixed level {n0} ({fixed[n0][0] if n0 else '-'} triangles)")
    return fixed, adaptive


# -- output ------------------------------------------------------------------------------
STYLE = {"fixed": ("tab:blue", "o", "-"), "flat normals": ("tab:orange", "s", "-"),
         "adaptive": ("tab:green", "*", ""), "adaptive 0.1 px": ("tab:olive", "P", ""),
         "adaptive + spp": ("tab:red", "D", "-"), "flat adaptive": ("tab:purple", "X", "")}
PERCENT = None          # a matplotlib formatter, made once matplotlib is imported
PANELS = [("whole_mean", "mean |error|, whole image (levels)"),
          ("shading_over", "shading: pixels > 1 level off"),
          ("coverage", "silhouette: coverage mismatch")]


def require_matplotlib() -> None:
    """Stop with a one-line message (before minutes of measuring) when matplotlib is absent."""
    import importlib.util

    if importlib.util.find_spec("matplotlib") is None:
        raise SystemExit("chart_speed_accuracy.py draws with matplotlib, which x3dtrace does "
                         "not install: pip install -e '.[chart]' (or pip install matplotlib)")


def plot(results, sweep, path: Path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    global PERCENT
    PERCENT = matplotlib.ticker.FuncFormatter(lambda y, _: f"{100 * y:g} %")
    n_rows = len(results) + (1 if sweep else 0)
    fig, axes = plt.subplots(n_rows, 3, figsize=(15, 4.2 * n_rows), squeeze=False)
    for r, (name, (w, h), rows) in enumerate(results):
        for c, (key, title) in enumerate(PANELS):
            ax = axes[r][c]
            for family, (color, marker, line) in STYLE.items():
                pts = [row for row in rows if row["family"] == family]
                if not pts:
                    continue
                x = [p["seconds"] for p in pts]
                y = [max(p[key], 1e-5) for p in pts]
                ax.plot(x, y, marker=marker, linestyle=line or "none", color=color,
                        label=family, markersize=9 if marker == "*" else 6)
                if family in ("fixed", "flat normals", "adaptive + spp"):
                    for p, xi, yi in zip(pts, x, y):
                        tag = p["label"].split()[-1]
                        ax.annotate(tag, (xi, yi), fontsize=7, xytext=(3, 3),
                                    textcoords="offset points", color=color)
            ax.set_xscale("log")
            ax.set_yscale("log")
            ax.set_xlabel("median render time (s)")
            ax.set_title(f"{name} {w}x{h}: {title}", fontsize=10)
            ax.grid(True, which="both", alpha=0.3)
            ax.xaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
            if key != "whole_mean":
                ax.yaxis.set_major_formatter(PERCENT)
        axes[r][0].legend(fontsize=8)
    if sweep:
        fixed, adaptive = sweep
        ax = axes[-1][0]
        levels = sorted(fixed)
        ax.plot([fixed[n][0] for n in levels], [fixed[n][1] for n in levels], "o-",
                markersize=3, color="tab:blue", label="fixed level")
        for n in (8, 16, 32, 64, 128, 256):
            if n in fixed:
                ax.annotate(str(n), fixed[n], fontsize=7, xytext=(3, 3),
                            textcoords="offset points", color="tab:blue")
        for a in adaptive:
            ax.plot(a["triangles"], a["mismatch"], "*", markersize=11,
                    label=f"adaptive {a['tolerance']} px")
        ax.axhline(ACCEPT_BUDGET, color="grey", linestyle="--", linewidth=1)
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("triangles")
        ax.set_title(f"acceptance 2: spheres_sizes {ACCEPT_SIZE[0]}x{ACCEPT_SIZE[1]}, "
                     "coverage mismatch", fontsize=10)
        ax.yaxis.set_major_formatter(PERCENT)
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8)
        ax = axes[-1][1]
        names = [f"{a['tolerance']} px" for a in adaptive]
        ratio = [a["triangles"] / a["fixed_triangles"] if a["fixed_triangles"] else np.nan
                 for a in adaptive]
        ax.bar(names, ratio, color="tab:green")
        ax.axhline(0.5, color="grey", linestyle="--", linewidth=1)
        ax.set_ylabel("adaptive ÷ matching fixed level (triangles)")
        ax.set_title("acceptance 2: target ≤ 0.5", fontsize=10)
        axes[-1][2].axis("off")
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def pct(x, digits=2):
    return f"{100 * x:.{digits}f} %"


def notes(rows) -> list[str]:
    """A few sentences computed from the rows (so they stay true when regenerated)."""
    by = {r["label"]: r for r in rows}
    fixed = [r for r in rows if r["family"] == "fixed"]
    a = by["adaptive"]
    good = [r for r in fixed if r["whole_mean"] <= a["whole_mean"]]
    text = [f"* The adaptive rule: {a['triangles']:,} triangles, mean error "
            f"{a['whole_mean']:.3f} levels, coverage mismatch {pct(a['coverage'], 3)}."]
    if good:
        g = good[0]
        text.append(f"  The first fixed level at least as accurate over the whole image is "
                    f"{g['label']} ({g['triangles']:,} triangles, mean {g['whole_mean']:.3f}).")
    flat = [r for r in rows if r["family"] == "flat normals"]
    if flat and fixed:
        f, s32 = flat[-1], by.get("fixed 32")
        text.append(f"* Flat normals: at {f['label'].split()[-1]} segments still "
                    f"{pct(f['shading_over'])} of the shading pixels are more than 1 level "
                    f"off, against {pct(s32['shading_over'])} with interpolated normals at 32.")
    s4, s16 = by.get("adaptive spp 4"), by.get("adaptive spp 16")
    if s4 and s16 and "vs64_mean" in a:
        text.append(f"* Antialiasing: against the 64-sample image the mean error falls from "
                    f"{a['vs64_mean']:.3f} (spp 1) to {s4['vs64_mean']:.3f} (spp 4) and "
                    f"{s16['vs64_mean']:.3f} (spp 16), for {s4['seconds'] / a['seconds']:.1f}× "
                    f"and {s16['seconds'] / a['seconds']:.1f}× the time.")
    return text


def markdown(results, sweep, args, started, elapsed) -> str:
    load = os.getloadavg() if hasattr(os, "getloadavg") else (math.nan,) * 3
    out = [
        "# Speed against accuracy",
        "",
        "Generated by `python tools/chart_speed_accuracy.py --out docs/` "
        f"({time.strftime('%Y-%m-%d %H:%M', time.localtime(started))}, {elapsed / 60:.1f} "
        f"min, {platform.machine()}, {os.cpu_count()} CPUs, render threads 2, median of "
        f"{args.repeats} runs after a warm-up; load average at the end "
        f"{load[0]:.1f} / {load[1]:.1f} / {load[2]:.1f}: other processes shared the machine, "
        "so read times to ±20 %).  Chart: `speed_accuracy.png`.",
        "",
        "Every error is in 8-bit levels, `round(clamp(I)·255)`, against "
        "`x3dtrace.diagnostics.analytic.render_analytic`: the same camera rays intersected with the "
        "exact Box, Sphere, Cone and Cylinder in float64 and shaded by the same "
        "`shade.shade`, so the differences are tessellation (and float32 inside Embree) "
        "only.  Columns:",
        "",
        "* **time**: median wall time of a cold `Scene.render_result` (a fresh `Scene` of "
        "the parsed graph each run, so tessellation, flatten, the Embree build, cast and "
        "shade are all paid; a `Scene` re-rendering an unchanged frame skips the first "
        "three); PNG writing excluded.",
        "* **mean, > 1**: whole image, mean absolute error over channels and the share of "
        "pixels whose worst channel is more than 1 level off; **PSNR** in dB.",
        "* **shading**: the same over pixels that both images cover fully and where both "
        "see the same shape (`metrics.split_errors` with shape ids): facet normals, not "
        "silhouettes.",
        "* **coverage**: the silhouette error, mean |coverage − reference coverage| "
        "(at spp 1 the share of pixels covered by exactly one image).",
        "",
        "**Supersampled rows (spp 4, 16)** are compared with the analytic image of the "
        "*same* sub-pixel samples (`render.sample_offsets(spp)`, exact colours averaged per "
        "pixel).  Against a 1-sample reference every antialiased edge pixel would count as "
        "an error of up to the full contrast across the edge, so the edges, not the "
        "tessellation, would dominate and more samples would look *worse*.  With the same "
        "samples, the columns measure what the tessellation costs at that spp.  What "
        "antialiasing itself buys is in the column **vs 64 spp**: the error against a "
        "64-sample analytic image, close to the pixel's area average.",
        "",
    ]
    for name, (w, h), rows in results:
        out += [f"## {name} at {w}x{h}", ""] + notes(rows) + ["",
                "| method | triangles | segments | time (ms) | mean | > 1 | PSNR (dB) | "
                "shading mean | shading > 1 | shading max | coverage | vs 64 spp: mean, > 1 |",
                "|---|---:|---|---:|---:|---:|---:|---:|---:|---:|---:|---|"]
        for r in rows:
            segs = r["segments"]
            segs = ("–" if not segs else f"{segs[0]}" if len(segs) == 1
                    else f"{segs[0]}–{segs[-1]}")
            vs64 = (f"{r['vs64_mean']:.3f}, {pct(r['vs64_over'])}" if "vs64_mean" in r else "")
            out.append(
                f"| {r['label']} | {r['triangles']:,} | {segs} | {1000 * r['seconds']:.0f} | "
                f"{r['whole_mean']:.3f} | {pct(r['whole_over'])} | {r['psnr']:.1f} | "
                f"{r['shading_mean']:.3f} | {pct(r['shading_over'])} | {r['shading_max']} | "
                f"{pct(r['coverage'], 3)} | {vs64} |")
        out.append("")
    if sweep:
        fixed, adaptive = sweep
        w, h = ACCEPT_SIZE
        out += [f"## Acceptance 2: adaptive against fixed levels (spheres_sizes at {w}x{h})",
                "",
                "Twelve spheres of 1 to 400 pixels in radius (`scenes/bench/spheres_sizes.x3d`); "
                "spp 1, coverage compared pixel by pixel with the analytic image.  Target: "
                f"mismatch ≤ {pct(ACCEPT_BUDGET, 1)} with at most half the triangles of the "
                "smallest fixed level that reaches the same mismatch (fixed levels "
                "8–64 in steps of 4, then every even level to 256).",
                "",
                "| adaptive rule | triangles | segments per sphere (400 px … 1 px) | mismatch | "
                "first fixed level as good | its triangles | ratio |",
                "|---|---:|---|---:|---:|---:|---:|"]
        for a in adaptive:
            ratio = a["triangles"] / a["fixed_triangles"] if a["fixed_triangles"] else math.nan
            label = "default (tolerance_px 0.5)" if a["tolerance"] == 0.5 else \
                f"tolerance_px {a['tolerance']}"
            out.append(f"| {label} | {a['triangles']:,} | {' '.join(map(str, a['segments']))} | "
                       f"{pct(a['mismatch'], 4)} | {a['fixed_level']} | "
                       f"{a['fixed_triangles']:,} | {ratio:.2f} |")
        out += ["", "Fixed levels:", "",
                "| level | triangles | mismatch |", "|---:|---:|---:|"]
        for n in sorted(fixed):
            if n <= 64 or n % 8 == 0:
                out.append(f"| {n} | {fixed[n][0]:,} | {pct(fixed[n][1], 4)} |")
        out.append("")
    return "\n".join(out)


# -- scenes -------------------------------------------------------------------------------
def spheres_sizes_x3d() -> str:
    """scenes/bench/spheres_sizes.x3d: twelve spheres from 1 to 400 px in radius at 2048x1024."""
    width, height, fov = 2048, 1024, math.pi / 4
    focal = (height / 2) / math.tan(fov / 2)
    spheres = [  # radius on screen (px, on-axis formula), centre (px), depth, diffuse colour
        (400, 520, 512, 5, "0.8 0.3 0.2"), (200, 1180, 260, 8, "0.2 0.7 0.3"),
        (150, 1200, 760, 12, "0.2 0.4 0.9"), (100, 1560, 180, 16, "0.9 0.8 0.2"),
        (75, 1560, 520, 20, "0.7 0.2 0.8"), (50, 1860, 150, 24, "0.2 0.8 0.8"),
        (25, 1860, 400, 28, "0.9 0.5 0.1"), (12, 1560, 800, 32, "0.6 0.6 0.6"),
        (6, 1700, 800, 36, "0.9 0.2 0.4"), (3, 1800, 800, 40, "0.4 0.9 0.2"),
        (2, 1880, 800, 44, "0.3 0.3 0.9"), (1, 1950, 800, 48, "1 1 1")]
    shapes = []
    for rp, px, py, depth, color in spheres:
        x, y = (px - width / 2) / focal * depth, (height / 2 - py) / focal * depth
        radius = depth * math.sin(math.atan(rp / focal))     # rp = focal·tan(asin(R/d))
        shapes.append(
            f'    <Transform DEF="S{rp}" translation="{x:.6f} {y:.6f} {-depth}">\n'
            f'      <Shape><Sphere radius="{radius:.6f}"/><Appearance><Material '
            f'diffuseColor="{color}" specularColor="0.5 0.5 0.5" shininess="0.3"/>'
            f'</Appearance></Shape>\n    </Transform>')
    return f"""<?xml version="1.0" encoding="UTF-8"?>
<!-- Acceptance 2 (adaptive tessellation): twelve spheres whose radii on screen are
     400, 200, 150, 100, 75, 50, 25, 12, 6, 3, 2 and 1 pixels at 2048x1024 (on the
     axis, focal·tan(asin(R/d)); off-axis ones project up to 9 % wider radially),
     at depths 5 to 48.  Written by spheres_sizes_x3d() in
     tools/chart_speed_accuracy.py; compared with x3dtrace.diagnostics.analytic by
     tests/reference/test_adaptive_tessellation.py and the chart tool. -->
<X3D version="3.3">
  <Scene>
    <Viewpoint position="0 0 0" fieldOfView="{fov:.6f}"/>
    <NavigationInfo headlight="false"/>
    <Background skyColor="0.05 0.05 0.1"/>
    <DirectionalLight direction="-0.4 -0.5 -0.75"/>
{chr(10).join(shapes)}
  </Scene>
</X3D>
"""


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=ROOT / "docs", help="folder for the png and md")
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--quick", action="store_true", help="skip the acceptance-2 sweep")
    ap.add_argument("--write-scenes", action="store_true",
                    help="rewrite scenes/bench/spheres_sizes.x3d and stop")
    args = ap.parse_args(argv)
    if args.write_scenes:
        (BENCH / "spheres_sizes.x3d").write_text(spheres_sizes_x3d())
        return 0
    require_matplotlib()
    started = time.time()
    results = []
    for name, w, h in SCENES:
        print(f"{name} {w}x{h}", flush=True)
        results.append((name, (w, h), measure_scene(BENCH / name, w, h, args.repeats)))
    sweep = None
    if not args.quick:
        print(f"acceptance 2 sweep at {ACCEPT_SIZE[0]}x{ACCEPT_SIZE[1]}", flush=True)
        sweep = acceptance_sweep()
    args.out.mkdir(parents=True, exist_ok=True)
    plot(results, sweep, args.out / "speed_accuracy.png")
    (args.out / "speed_accuracy.md").write_text(
        markdown(results, sweep, args, started, time.time() - started) + "\n")
    print(f"wrote {args.out / 'speed_accuracy.png'} and {args.out / 'speed_accuracy.md'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
