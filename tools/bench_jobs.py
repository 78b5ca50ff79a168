#!/usr/bin/env python3
"""Does ``--jobs`` pay?  Whole ``x3dtrace animate`` processes, serial against --jobs N.

    python tools/bench_jobs.py [--scene PATH ...] [--size 320x240] [--spp 4] [--jobs 1,2]
                               [--frames N] [--repeat 3] [--startup] [--code DIR]
                               [--json out.json]

Default scenes: the course's danca.x3d (192 frames, 8 s at 24 fps) and voltas.x3d
(textured, 240 frames) from ../shared.  Each run is a fresh ``x3dtrace animate`` process
writing PNG frames into a temporary folder, timed from start to exit (import, load,
worker start-up and the writes included); the jobs values of one repeat run one after
another, so that the load of a shared machine falls on all of them alike.  Printed per
scene and jobs value: the median wall time and frames/s over the repeats, every
repeat's figure, and whether the frames are byte-identical to the serial run's; the
load averages (``os.getloadavg``) before and after.

``--startup`` also measures, in this process, what a worker costs: render_sequence with
workers forced (worker_start=0), the seconds from starting them until one had loaded
the scene and until its first frame arrived (medians) — what
x3dtrace.output.sequence.WORKER_START_S stands for.  Exit status 1 if a frame differs.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
COURSE = ROOT.parent / "shared" / "scenes" / "renderizador" / "3D" / "animacoes"
SCENES = [COURSE / "danca" / "danca.x3d", COURSE / "voltas" / "voltas.x3d"]


def _frames(folder: Path) -> dict:
    return {p.name: p.read_bytes() for p in sorted(folder.glob("*.png"))}


def _run(scene: Path, folder: Path, args, jobs: int) -> float:
    cmd = [sys.executable, "-m", "x3dtrace.cli", "animate", str(scene), "--size", args.size,
           "--spp", str(args.spp), "--jobs", str(jobs), "-o", str(folder / "f_%05d.png")]
    if args.frames:
        cmd += ["--frames", str(args.frames)]
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, check=False, capture_output=True, text=True, cwd=args.code)
    wall = time.perf_counter() - t0
    if proc.returncode != 0:
        raise SystemExit(f"{' '.join(cmd)} failed:\n{proc.stderr}")
    note = proc.stderr.strip()
    if note:
        print(f"  ({scene.stem}, jobs {jobs}: {note})", file=sys.stderr)
    return wall


def _startup(scene: Path, args) -> dict:
    sys.path.insert(0, str(ROOT))
    from x3dtrace.output.sequence import FrameFiles, SequenceJob, frame_times, render_sequence

    w, h = (int(v) for v in args.size.lower().split("x"))
    ready, first = [], []
    for _ in range(args.repeat):
        with tempfile.TemporaryDirectory(prefix="x3dtrace-bench-") as tmp:
            report = render_sequence(SequenceJob(scene, w, h, spp=args.spp),
                                     frame_times(0, 24, 24), FrameFiles(f"{tmp}/%d.png"),
                                     jobs=2, worker_start=0)
        ready.append(report.worker_ready)
        first.append(report.worker_first)
    return {"worker_ready_s": statistics.median(ready),
            "worker_first_frame_s": statistics.median(first)}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scene", type=Path, action="append",
                    help="scene to animate (repeatable; default danca and voltas)")
    ap.add_argument("--size", default="320x240")
    ap.add_argument("--spp", type=int, default=4, help="samples per pixel (animate's 4)")
    ap.add_argument("--jobs", default="1,2", help="comma-separated jobs values (default 1,2)")
    ap.add_argument("--frames", type=int, help="frames (default: one cycle of the scene)")
    ap.add_argument("--repeat", type=int, default=3, help="runs of each (default 3)")
    ap.add_argument("--startup", action="store_true", help="also time a worker's start-up")
    ap.add_argument("--code", type=Path, default=ROOT,
                    help="folder whose x3dtrace package the runs import (default this "
                         "checkout; e.g. an unpacked older version to compare with)")
    ap.add_argument("--json", type=Path, help="also write the figures as JSON")
    args = ap.parse_args(argv)
    scenes = args.scene or [s for s in SCENES if s.exists()]
    jobs_list = [int(j) for j in args.jobs.split(",")]

    load_before = os.getloadavg()
    walls = {(s, j): [] for s in scenes for j in jobs_list}
    counts, identical = {}, {s: True for s in scenes}
    with tempfile.TemporaryDirectory(prefix="x3dtrace-bench-") as tmp:
        for r in range(args.repeat):
            for scene in scenes:
                reference = None
                for jobs in jobs_list:
                    folder = Path(tmp) / f"{scene.stem}-{r}-{jobs}"
                    walls[scene, jobs].append(_run(scene, folder, args, jobs))
                    data = _frames(folder)
                    counts[scene] = len(data)
                    if reference is None:
                        reference = data
                    identical[scene] &= data == reference
    load_after = os.getloadavg()

    print(f"{os.cpu_count()} CPUs, {args.size}, spp {args.spp}, {args.repeat} repeats; load "
          f"average before {' '.join(f'{v:.2f}' for v in load_before)}, after "
          f"{' '.join(f'{v:.2f}' for v in load_after)}")
    print("| scene | frames | jobs | median wall s | median frames/s | each run s | "
          "bytes = serial |")
    print("|---|---|---|---|---|---|---|")
    rows = []
    for scene in scenes:
        for jobs in jobs_list:
            w = walls[scene, jobs]
            med = statistics.median(w)
            rows.append({"scene": scene.stem, "frames": counts[scene], "jobs": jobs,
                         "walls": w, "median_wall_s": med, "median_fps": counts[scene] / med})
            print(f"| {scene.stem} | {counts[scene]} | {jobs} | {med:.2f} | "
                  f"{counts[scene] / med:.1f} | {' '.join(f'{x:.2f}' for x in w)} | "
                  f"{'yes' if identical[scene] else 'NO'} |")
    startup = {}
    if args.startup:
        for scene in scenes:
            startup[scene.stem] = _startup(scene, args)
            print(f"{scene.stem}: a worker is ready (scene loaded) "
                  f"{startup[scene.stem]['worker_ready_s']:.2f} s after it is started, its "
                  f"first frame arrives after {startup[scene.stem]['worker_first_frame_s']:.2f}"
                  " s (medians)")
    if args.json:
        args.json.write_text(json.dumps({"size": args.size, "spp": args.spp, "runs": rows,
                                         "load_before": load_before, "load_after": load_after,
                                         "startup": startup}, indent=1))
    return 0 if all(identical.values()) else 1


if __name__ == "__main__":
    sys.exit(main())
