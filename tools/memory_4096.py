#!/usr/bin/env python3
"""Peak memory of a 4096×4096, spp 1 render and its PNG write, in a fresh process.

    python tools/memory_4096.py [--scene scenes/demo.x3d] [--size 4096x4096] [--trace]

Target: under 2 GB.  The measurement runs in a child process (so nothing this
process imported or allocated counts) and reads ``resource.getrusage``'s
``ru_maxrss`` there: after imports and loading, after the render, and after
``save_png``.  ``--trace`` runs the child again under tracemalloc (numpy
reports its array buffers to it) and prints the peak of each phase and the
largest allocation sites at the peak, to show where the memory goes; it is
slower and its own bookkeeping adds to the RSS, so its numbers are not the
measurement.  The default scene is the repository's demo (primitives, an
IndexedFaceSet with colours, spot, point and directional lights, a sky
gradient), a stand-in for the course scenes.
"""

from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
TARGET_MB = 2048


def _maxrss_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024    # KiB on Linux


def child(scene_path: str, width: int, height: int, out: str, trace: bool,
          alpha: bool = False) -> dict:
    sys.path.insert(0, str(ROOT))
    if trace:
        import tracemalloc
        tracemalloc.start(12)
    import x3dtrace

    report = {"scene": scene_path, "size": [width, height], "alpha": alpha}
    scene = x3dtrace.load(scene_path)
    scene.render_result(16, 16)                      # numba and Embree initialised
    report["after_load_mb"] = _maxrss_mb()
    if trace:
        tracemalloc.reset_peak()
    t0 = time.perf_counter()
    result = scene.render_result(width, height, spp=1)
    report["render_s"] = time.perf_counter() - t0
    report["after_render_mb"] = _maxrss_mb()
    if trace:
        report["render_traced_peak_mb"] = tracemalloc.get_traced_memory()[1] / 2 ** 20
        tracemalloc.reset_peak()
        snap_before = tracemalloc.take_snapshot()
    t0 = time.perf_counter()
    x3dtrace.save_png(result.color, out, result.alpha if alpha else None)
    report["write_s"] = time.perf_counter() - t0
    report["after_write_mb"] = _maxrss_mb()
    report["peak_mb"] = report["after_write_mb"]
    if trace:
        report["write_traced_peak_mb"] = tracemalloc.get_traced_memory()[1] / 2 ** 20
        report["held_during_write_mb"] = sum(
            s.size for s in snap_before.statistics("filename")) / 2 ** 20
        report["result_arrays_mb"] = {k: getattr(result, k).nbytes / 2 ** 20
                                      for k in ("color", "alpha", "tri")}
    return report


def _peak_sites(scene_path, width, height, out) -> list[str]:
    """The largest allocations alive at save_png's peak (a second traced pass)."""
    import tracemalloc

    import numpy as np

    sys.path.insert(0, str(ROOT))
    import x3dtrace
    from x3dtrace.output import image as output

    scene = x3dtrace.load(scene_path)
    color = scene.render_result(width, height, spp=1).color
    snaps = []
    original = np.round

    def spy(*a, **k):                    # to_8bit's np.round runs at the peak of to_8bit
        snaps.append(tracemalloc.take_snapshot())
        return original(*a, **k)

    tracemalloc.start(12)
    output.np.round = spy
    try:
        x3dtrace.save_png(color, out)
    finally:
        output.np.round = original
    lines = []
    if snaps:
        for stat in snaps[0].statistics("traceback")[:6]:
            frame = stat.traceback[-1]
            lines.append(f"{stat.size / 2 ** 20:8.0f} MB  {frame.filename}:{frame.lineno}")
    return lines


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scene", default=str(ROOT / "scenes" / "demo.x3d"))
    ap.add_argument("--size", default="4096x4096")
    ap.add_argument("--trace", action="store_true", help="also show where the memory goes")
    ap.add_argument("--alpha", action="store_true", help="write RGBA, as render --alpha does")
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--child-sites", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--out", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    w, h = (int(v) for v in args.size.lower().split("x"))
    if args.child:
        print(json.dumps(child(args.scene, w, h, args.out, args.trace, args.alpha)))
        return 0
    if args.child_sites:
        print(json.dumps(_peak_sites(args.scene, w, h, args.out)))
        return 0
    with tempfile.TemporaryDirectory(prefix="x3dtrace-mem-") as tmp:
        out = str(Path(tmp) / "out.png")
        base = [sys.executable, __file__, "--scene", args.scene, "--size", args.size,
                "--out", out] + (["--alpha"] if args.alpha else [])
        report = json.loads(subprocess.run(base + ["--child"], check=True, capture_output=True,
                                           text=True).stdout)
        if args.trace:
            report["traced"] = json.loads(subprocess.run(
                base + ["--child", "--trace"], check=True, capture_output=True,
                text=True).stdout)
            report["sites_at_to_8bit_peak"] = json.loads(subprocess.run(
                base + ["--child-sites"], check=True, capture_output=True, text=True).stdout)
    report["target_mb"] = TARGET_MB
    report["pass"] = report["peak_mb"] < TARGET_MB
    if args.json:
        print(json.dumps(report, indent=1))
    else:
        rgba = " RGBA" if args.alpha else ""
        print(f"{report['scene']} {w}x{h} spp 1{rgba}: peak RSS {report['peak_mb']:.0f} MB "
              f"({'under' if report['pass'] else 'OVER'} {TARGET_MB} MB)")
        print(f"  after imports and load {report['after_load_mb']:.0f} MB, after render "
              f"{report['after_render_mb']:.0f} MB ({report['render_s']:.1f} s), after PNG "
              f"write {report['after_write_mb']:.0f} MB ({report['write_s']:.1f} s)")
        if args.trace:
            t = report["traced"]
            print(f"  traced peaks: render {t['render_traced_peak_mb']:.0f} MB, write "
                  f"{t['write_traced_peak_mb']:.0f} MB (of which held before the write "
                  f"{t['held_during_write_mb']:.0f} MB; result arrays "
                  + ", ".join(f"{k} {v:.0f}" for k, v in t["result_arrays_mb"].items()) + " MB)")
            print("  largest allocations alive inside to_8bit:")
            for line in report["sites_at_to_8bit_peak"]:
                print("   ", line)
    return 0 if report["pass"] else 1


if __name__ == "__main__":
    sys.exit(main())
