#!/usr/bin/env python3
"""Benchmark an animation: frames per second serial and with --jobs, against one still.

    python tools/bench_animation.py [--scene PATH] [--size 320x240] [--fps 24] [--duration 8]
                                    [--spp 1] [--jobs 1,2] [--json out.json]

Default scene: the course seed's danca.x3d (../shared), else scenes/spline.x3d,
which is the same scene.  Every run writes PNG frames into a temporary folder
through x3dtrace.output.sequence.render_sequence, exactly as ``x3dtrace animate``
does, so the figures include evaluating, flattening, the Embree build,
tracing, shading and the PNG write.

Printed:
* still: a whole ``x3dtrace render`` process (start-up, import, load, render,
  write), one ``render_result`` on a freshly loaded scene (cold: the process's
  first render, tessellation included) and the median of a few more on the same
  scene (warm cache);
* per jobs value: wall time, time to the first frame (worker start-up), frames/s
  overall and after the first frame, ms per frame, and the per-frame time as
  a ratio of the cold and warm still times; the jobs > 1 frames are checked to
  be byte-identical to the serial ones;
* the serial run's split of a frame's time by stage (RenderResult.timings,
  cast and shade summed over the render's threads).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
import warnings
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DANCA = ROOT.parent / "shared" / "scenes" / "renderizador" / "3D" / "animacoes" / "danca" / \
    "danca.x3d"


def _size(text):
    w, h = text.lower().split("x")
    return int(w), int(h)


def main(argv=None) -> int:
    sys.path.insert(0, str(ROOT))
    import x3dtrace
    from x3dtrace.output.sequence import (
        STAGES,
        FrameFiles,
        SequenceJob,
        frame_count,
        frame_times,
        render_sequence,
    )

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scene", type=Path, default=DANCA if DANCA.exists()
                    else ROOT / "scenes" / "spline.x3d")
    ap.add_argument("--size", type=_size, default=(320, 240))
    ap.add_argument("--fps", type=float, default=24.0)
    ap.add_argument("--duration", type=float, default=8.0)
    ap.add_argument("--start", type=float, default=0.0)
    ap.add_argument("--spp", type=int, default=1)
    ap.add_argument("--jobs", default="1,2", help="comma-separated jobs values (default 1,2)")
    ap.add_argument("--threads", type=int, default=None,
                    help="render threads per process (default 2 serial, 1 per job)")
    ap.add_argument("--stills", type=int, default=5, help="warm stills to average (default 5)")
    ap.add_argument("--json", type=Path, help="also write the figures as JSON")
    args = ap.parse_args(argv)

    width, height = args.size
    count = frame_count(args.duration, args.fps)
    times = frame_times(args.start, args.fps, count)
    jobs_list = [int(j) for j in args.jobs.split(",")]

    def threads_for(jobs):
        return args.threads if args.threads is not None else (2 if jobs == 1 else 1)

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", x3dtrace.X3DWarning)
        # -- one still: cold (fresh scene) and warm (same scene again) ---------------------
        t0 = time.perf_counter()
        scene = x3dtrace.load(args.scene)
        load_s = time.perf_counter() - t0
        opts = dict(threads=threads_for(1))
        t0 = time.perf_counter()
        scene.render_result(width, height, spp=args.spp, time=times[len(times) // 2], **opts)
        cold = time.perf_counter() - t0
        warm_times = []
        for i in range(args.stills):
            t = times[(i * 7 + 1) % len(times)]
            t0 = time.perf_counter()
            scene.render_result(width, height, spp=args.spp, time=t, **opts)
            warm_times.append(time.perf_counter() - t0)
        warm = sorted(warm_times)[len(warm_times) // 2]
        # the still as a user gets it: a whole `x3dtrace render` process
        import subprocess
        with tempfile.TemporaryDirectory(prefix="x3dtrace-bench-") as tmp:
            t0 = time.perf_counter()
            subprocess.run([sys.executable, "-m", "x3dtrace.cli", "render", str(args.scene),
                            "--size", f"{width}x{height}", "--spp", str(args.spp),
                            "--time", repr(times[len(times) // 2]), "-o",
                            str(Path(tmp) / "still.png")], check=True, capture_output=True)
            cli_still = time.perf_counter() - t0

        runs = []
        with tempfile.TemporaryDirectory(prefix="x3dtrace-bench-") as tmp:
            reference = None
            for jobs in jobs_list:
                folder = Path(tmp) / f"jobs{jobs}"
                job = SequenceJob(args.scene, width, height, spp=args.spp,
                                  options={"threads": threads_for(jobs)})
                fresh = x3dtrace.load(args.scene)
                report = render_sequence(job, times, FrameFiles(str(folder / "f_%05d.png")),
                                         fps=args.fps, jobs=jobs, scene=fresh)
                data = {p.name: p.read_bytes() for p in sorted(folder.iterdir())}
                if reference is None:
                    reference = data
                identical = data == reference
                per_frame = report.wall / count
                steady = (report.wall - report.first) / max(1, count - 1)
                runs.append(dict(jobs=jobs, threads=threads_for(jobs), wall_s=report.wall,
                                 first_frame_s=report.first, steady_fps=1 / steady,
                                 fps=count / report.wall, ms_per_frame=1000 * per_frame,
                                 ratio_cli=per_frame / cli_still, ratio_cold=per_frame / cold,
                                 ratio_warm=per_frame / warm,
                                 identical_to_serial=identical,
                                 split_ms={k: 1000 * v for k, v in report.per_frame().items()}))

    print(f"scene {args.scene.name}: {width}x{height}, spp {args.spp}, {count} frames "
          f"({args.duration:g} s at {args.fps:g} fps), {os.cpu_count()} CPUs, "
          f"load {1000 * load_s:.0f} ms")
    print(f"one still: `x3dtrace render` process {1000 * cli_still:.0f} ms; in-process cold "
          f"{1000 * cold:.1f} ms (first render, tessellation included), warm "
          f"{1000 * warm:.1f} ms (median of {args.stills})")
    print()
    print("| jobs | threads/job | wall s | first frame s | frames/s | frames/s after the first "
          "| ms/frame | ÷ CLI still | ÷ cold still | ÷ warm still | bytes = serial |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for r in runs:
        print(f"| {r['jobs']} | {r['threads']} | {r['wall_s']:.2f} | {r['first_frame_s']:.2f} | "
              f"{r['fps']:.1f} | {r['steady_fps']:.1f} | "
              f"{r['ms_per_frame']:.1f} | {r['ratio_cli']:.3f} | {r['ratio_cold']:.2f} | {r['ratio_warm']:.2f} | "
              f"{'yes' if r['identical_to_serial'] else 'NO'} |")
    serial = runs[0]["split_ms"]
    print()
    print("serial, mean ms per frame by stage (cast and shade summed over threads):")
    print("| " + " | ".join(STAGES) + " |")
    print("|" + "---|" * len(STAGES))
    print("| " + " | ".join(f"{serial[s]:.2f}" for s in STAGES) + " |")
    if args.json:
        args.json.write_text(json.dumps(dict(scene=str(args.scene), size=[width, height],
                                             spp=args.spp, frames=count, cli_still_s=cli_still,
                                             cold_still_s=cold,
                                             warm_still_s=warm, load_s=load_s, runs=runs),
                                        indent=1))
    return 0 if all(r["identical_to_serial"] for r in runs) else 1


if __name__ == "__main__":
    sys.exit(main())
