#!/usr/bin/env python3
"""Render a folder of X3D scenes and compare them with reference PNGs.

    python tools/compare_refs.py [--scenes DIR] [--refs DIR] [--tolerance 2] [--only SUBSTR]

Defaults: the course scenes in ../shared/scenes/renderizador/3D and their
X_ITE renders in ../shared/scenes/renderizador/xite (index.json lists them,
with times for animated scenes).  Prints a markdown table: per scene, the
share of pixels within the tolerance on meshes/Box faces covered by both,
the same for curved primitives (reported only), the coverage mismatch and
PSNR over the whole image.

Textures use x3dtrace's default filter (trilinear, as ``x3dtrace compare``
renders); ``--texture-filter xite`` filters them as X_ITE's reference renders
show them (:mod:`x3dtrace.textures.texture`), which is what the textured scenes' 97 %
criterion at 4 levels is measured with.
"""

from __future__ import annotations

import argparse
import json
import sys
import warnings
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SHARED = ROOT.parent / "shared" / "scenes" / "renderizador"


def jobs(scenes: Path, refs: Path):
    """(scene path, reference png, time) for every reference in index.json, or by name."""
    index = refs / "index.json"
    if index.exists():
        data = json.loads(index.read_text())
        times = data.get("times", [])
        for entry in data["scenes"]:
            if entry.get("status") != "ok":
                continue
            scene = scenes / entry["scene"]
            png = refs / entry["file"]
            yield scene, png, 0.0
            if entry.get("animated"):
                for t in times:
                    timed = png.with_name(f"{png.stem}_t{t:g}.png" if t != int(t)
                                          else f"{png.stem}_t{t:.1f}.png")
                    if timed.exists():
                        yield scene, timed, float(t)
    else:
        for png in sorted(refs.rglob("*.png")):
            scene = scenes / png.relative_to(refs).with_suffix(".x3d")
            if scene.exists():
                yield scene, png, 0.0


def main(argv=None) -> int:
    import x3dtrace
    from x3dtrace.diagnostics.compare import compare_scene

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenes", type=Path, default=SHARED / "3D")
    ap.add_argument("--refs", type=Path, default=SHARED / "xite")
    ap.add_argument("--tolerance", type=int, default=2)
    ap.add_argument("--only", default="", help="only scenes whose path contains this")
    ap.add_argument("--static", action="store_true", help="t = 0 references only")
    ap.add_argument("--json", type=Path, help="also write the figures as JSON")
    ap.add_argument("--no-straighten", action="store_true",
                    help="keep viewpoint roll (X_ITE, the default reference, removes it)")
    ap.add_argument("--texture-filter", choices=("trilinear", "xite"), default="trilinear",
                    help="texture filter to render with (default trilinear, x3dtrace's own; "
                         "xite: as the X_ITE references filter)")
    args = ap.parse_args(argv)
    if not args.refs.exists():
        print(f"no reference folder {args.refs}", file=sys.stderr)
        return 2
    rows = []
    print(f"texture filter: {args.texture_filter}\n")
    print(f"| scene | t | mesh/Box px | within {args.tolerance} | curved px | within "
          f"{args.tolerance} | coverage mismatch | PSNR dB |")
    print("|---|---|---|---|---|---|---|---|")
    for scene_path, png, t in jobs(args.scenes, args.refs):
        if args.only not in str(scene_path) or (args.static and t):
            continue
        name = str(scene_path.relative_to(args.scenes)) if scene_path.is_relative_to(
            args.scenes) else str(scene_path)
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            try:
                cmp = compare_scene(x3dtrace.load(scene_path), png, time=t,
                                    tolerance=args.tolerance,
                                    straighten_horizon=not args.no_straighten,
                                    texture_filter=args.texture_filter)
            except x3dtrace.X3DError as exc:
                print(f"| {name} | {t:g} | error: {exc} |||||")
                continue
        notes = sorted({str(w.message).split(": ")[-1] for w in caught
                        if issubclass(w.category, x3dtrace.X3DWarning)})
        rows.append({"scene": name, "time": t, "flat_pixels": cmp.flat.pixels,
                     "flat_within": cmp.flat.fraction_within, "curved_pixels": cmp.curved.pixels,
                     "curved_within": cmp.curved.fraction_within,
                     "coverage_mismatch": cmp.coverage_mismatch, "psnr": cmp.whole.psnr,
                     "warnings": notes})
        print(f"| {name} | {t:g} | {cmp.flat.pixels} | {100 * cmp.flat.fraction_within:.2f} % | "
              f"{cmp.curved.pixels} | {100 * cmp.curved.fraction_within:.2f} % | "
              f"{100 * cmp.coverage_mismatch:.2f} % | {cmp.whole.psnr:.1f} |"
              + (f" {'; '.join(notes)}" if notes else ""))
    if args.json:
        args.json.write_text(json.dumps(rows, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
