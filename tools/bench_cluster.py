#!/usr/bin/env python3
"""Benchmark cluster rendering: frames per second serial, with --jobs and on dask.

    python tools/bench_cluster.py [--scene PATH] [--size 320x240] [--fps 24] [--duration 3]
                                  [--spp 1] [--workers 2] [--json out.json]

Default scene: the course seed's danca.x3d (../shared), else scenes/spline.x3d.
Every run writes PNG frames into a temporary folder through
x3dtrace.output.sequence.render_sequence, as ``x3dtrace animate`` does, on a freshly
loaded scene:

* serial: one process, 2 render threads (``animate``'s default);
* ``--jobs N``: N spawned processes, 1 thread each;
* ``--scheduler local:N`` (cold): a LocalCluster of N single-threaded worker
  processes on 127.0.0.1 started for the run, bundle mode, 1 thread per frame:
  what ``x3dtrace animate --scheduler local:N`` costs;
* a cluster already running (warm): what a run on a standing cluster costs,
  its workers having imported x3dtrace and compiled the kernels on a few
  frames first; the warm run renders times half a frame later, so none of its
  frames was rendered before (it is compared with a serial render of those).

Printed per run: wall time (start-up included), time to the first frame,
frames/s overall and after the first frame, and whether the frames are
byte-identical to the serial ones (the warm run is compared with a serial
render of its own times).  Exit status 1 if any frame differs.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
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
    from x3dtrace.output import cluster
    from x3dtrace.output.sequence import (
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
    ap.add_argument("--duration", type=float, default=3.0)
    ap.add_argument("--spp", type=int, default=1)
    ap.add_argument("--workers", type=int, default=2,
                    help="processes for --jobs and local:N (default 2)")
    ap.add_argument("--json", type=Path, help="also write the figures as JSON")
    args = ap.parse_args(argv)

    width, height = args.size
    count = frame_count(args.duration, args.fps)
    times = frame_times(0.0, args.fps, count)
    warm_times = frame_times(0.5 / args.fps, args.fps, count)     # new keys: really rendered
    n = args.workers

    def run(folder, threads, times_, **how):
        job = SequenceJob(args.scene, width, height, spp=args.spp, options={"threads": threads})
        report = render_sequence(job, times_, FrameFiles(str(folder / "f_%05d.png")),
                                 fps=args.fps, scene=x3dtrace.load(args.scene), **how)
        frames = {p.name: p.read_bytes() for p in sorted(folder.iterdir())}
        return report, frames

    rows = []
    with warnings.catch_warnings(), tempfile.TemporaryDirectory(prefix="x3dtrace-bench-") as tmp:
        warnings.simplefilter("ignore", x3dtrace.X3DWarning)
        tmp = Path(tmp)
        _, reference = run(tmp / "serial0", 2, times)          # warms this process (numba)
        _, warm_reference = run(tmp / "serial_warm", 2, warm_times)
        plans = [("serial", 2, times, reference, {}),
                 (f"--jobs {n}", 1, times, reference, {"jobs": n}),
                 (f"--scheduler local:{n} (cold: cluster started)", 1, times, reference,
                  {"scheduler": f"local:{n}"})]
        for i, (label, threads, times_, ref, how) in enumerate(plans):
            report, frames = run(tmp / f"run{i}", threads, times_, **how)
            rows.append((label, threads, report, frames == ref))
        with cluster.connect(f"local:{n}") as client:
            run(tmp / "prime", 1, times[:2 * n], scheduler=client)   # import + compile
            report, frames = run(tmp / "warm", 1, warm_times, scheduler=client)
            rows.append((f"--scheduler local:{n} (warm: cluster running)", 1, report,
                         frames == warm_reference))

    print(f"scene {args.scene.name}: {width}x{height}, spp {args.spp}, {count} frames "
          f"({args.duration:g} s at {args.fps:g} fps), {os.cpu_count()} CPUs")
    print()
    print("| run | threads/frame | wall s | first frame s | frames/s | frames/s after the "
          "first | bytes = serial |")
    print("|---|---|---|---|---|---|---|")
    out = []
    for label, threads, r, same in rows:
        steady = (r.rendered - 1) / max(1e-9, r.wall - r.first)
        print(f"| {label} | {threads} | {r.wall:.2f} | {r.first:.2f} | "
              f"{r.rendered / r.wall:.1f} | {steady:.1f} | {'yes' if same else 'NO'} |")
        out.append(dict(run=label, threads=threads, wall_s=r.wall, first_frame_s=r.first,
                        fps=r.rendered / r.wall, steady_fps=steady, identical_to_serial=same))
    if args.json:
        args.json.write_text(json.dumps(dict(scene=str(args.scene), size=[width, height],
                                             spp=args.spp, frames=count, runs=out), indent=1))
    return 0 if all(r["identical_to_serial"] for r in out) else 1


if __name__ == "__main__":
    sys.exit(main())
