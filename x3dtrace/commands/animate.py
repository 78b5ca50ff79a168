"""``x3dtrace animate SCENE -o frames/frame_%04d.png``: a frame sequence or animation file.

Frame k is the scene at ``start + k/fps`` seconds, exactly what
``x3dtrace render --time start+k/fps`` gives with the same options: frame files take
the formats of ``render`` (the pattern's suffix: .png, .jpg, .webp, .tif, .exr, with
``--bit-depth`` and ``--quality``) and carry the same metadata, so ``--resume`` keeps
a frame file only when its metadata says it is this run's frame.

``--jobs N`` renders in N processes, this one included, each on max(1, CPUs // N)
threads unless ``--threads`` says otherwise.  This process renders the first two frames
and starts the N − 1 workers only when the frames left would take it more than twice a
worker's start-up (measured: about 1 s with the kernels compiled ahead of time, 3 s
when they come from numba's cache; ``X3DTRACE_WORKER_START=SECONDS`` overrides, 0 always
starts them); otherwise it renders them alone and says so on stderr.  The workers then
stay up for the whole sequence and take frames as they are free
(:func:`x3dtrace.output.sequence.render_sequence`).
"""

from __future__ import annotations

import sys

from x3dtrace.commands.options import (
    add_scene_options,
    check_scene_args,
    finite_float,
    positive_int,
    render_kwargs,
    report_output,
)
from x3dtrace.commands.render import add_format_options
from x3dtrace.model.errors import X3DError

#: Samples per pixel: the same default as ``render``, so a frame equals the still.
SPP_DEFAULT = 4


def _positive_float(text: str) -> float:
    import argparse
    import math

    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not (math.isfinite(value) and value > 0):
        raise argparse.ArgumentTypeError(f"must be a number > 0, not {text}")
    return value


def default_duration(scene) -> float:
    """The longest cycleInterval of the scene's enabled TimeSensors (one whole cycle,
    which loops seamlessly), or 1 s without one."""
    cycles = [float(n["cycleInterval"]) for n in scene.graph.walk()
              if n.type_name == "TimeSensor" and n["enabled"]]
    return max(cycles, default=1.0)


def run(args) -> int:
    check_scene_args(args)                         # sizes and ranges: before any scene
    from x3dtrace.commands.options import load_scene
    from x3dtrace.output.sequence import (
        AnimationFile,
        SequenceJob,
        check_output,
        frame_count,
        frame_times,
        parse_output,
        render_sequence,
    )

    if args.scheduler is not None and args.jobs > 1:
        raise X3DError("--jobs and --scheduler exclude each other (with --scheduler local:N, "
                       "N is the number of worker processes)")
    if args.shared_path and args.scheduler is None:
        raise X3DError("--shared-path needs --scheduler (it says how cluster workers read the "
                       "scene)")
    if args.scheduler is not None:
        from x3dtrace.output.cluster import check_scheduler

        check_scheduler(args.scheduler)                # bad address, no dask: fail now
    output = parse_output(args.output)                 # bad output: fail before loading
    if args.resume and isinstance(output, AnimationFile):
        raise X3DError(f"--resume needs frame files (a %d pattern): {args.output} is "
                       "written whole at the end")
    check_output(output, args.bit_depth, args.quality, args.alpha, args.fps)
    scene = load_scene(args)                           # errors and warnings, once, here
    if args.frames is not None:
        count = args.frames
    else:
        duration = args.duration if args.duration is not None else default_duration(scene)
        count = frame_count(duration, args.fps)
    times = frame_times(args.start, args.fps, count)
    _check_not_an_input(output, len(times), scene.files())
    options = render_kwargs(args)
    if args.threads is None:
        if args.scheduler is None:                     # the sequence shares out the CPUs
            options.pop("threads", None)
        else:
            options["threads"] = 1                     # one thread per cluster task
    width, height = args.size
    job = SequenceJob(args.scene, width, height, spp=args.spp, options=options,
                      alpha=args.alpha, allow_outside=tuple(args.allow_outside),
                      bit_depth=args.bit_depth, quality=args.quality)
    report = render_sequence(job, times, output, fps=args.fps, jobs=args.jobs,
                             resume=args.resume, scene=scene, scheduler=args.scheduler,
                             shared_path=args.shared_path,
                             progress=not args.quiet and sys.stderr.isatty(),
                             note=None if args.quiet else _note)
    rate = f", {report.rendered / report.wall:.2f} frames/s" if report.wall > 0 and \
        report.rendered else ""
    skipped = f" ({report.skipped} already there)" if report.skipped else ""
    report_output(args, f"{args.output}: {report.frames} frames{skipped}, {width}x{height}, "
                        f"spp {args.spp}, t = {times[0]:g} … {times[-1]:g} s at "
                        f"{args.fps:g} fps, {report.wall:.2f} s{rate}",
                  args.output, scene=args.scene, time=[times[0], times[-1]], size=args.size,
                  spp=args.spp, seconds=report.wall, frames=report.frames,
                  skipped=report.skipped, fps=args.fps)
    if not args.quiet and not args.json:
        if args.timings and report.rendered:
            split = ", ".join(f"{k} {v * 1000:.1f}" for k, v in report.per_frame().items())
            print(f"ms per frame: {split}")
    return 0


def _check_not_an_input(output, count: int, inputs) -> None:
    """No frame file (or the animation file) may be the scene or a file it reads."""
    from x3dtrace.output.image import check_output_path
    from x3dtrace.output.sequence import AnimationFile

    inputs = tuple(inputs)
    paths = [output.path] if isinstance(output, AnimationFile) else \
        {output.path(k) for k in range(count)}
    for path in paths:
        check_output_path(path, inputs)


def _note(line: str) -> None:
    print(line, file=sys.stderr)


def add_parser(sub) -> None:
    p = sub.add_parser("animate", help="render an animation: frame files, GIF, APNG, WebP, MP4",
                       description="Render frame k at START + k/FPS seconds for "
                                   "k = 0 … ceil(DURATION·FPS) − 1.")
    add_scene_options(p, spp_default=SPP_DEFAULT, overrides={"threads": {
        "default": None, "help": "threads per frame in each process; the pixels do not "
                                 "depend on it (default: the CPUs shared out among the "
                                 "--jobs processes; 1 with --scheduler)"}})
    p.add_argument("-o", "--output", required=True,
                   help="frame pattern with %%d, e.g. frames/frame_%%04d.png (numbered from "
                        "0; .jpg, .webp, .tif or .exr frames too), or one file: .gif, .apng, "
                        ".webp, .mp4 (needs x3dtrace[video])")
    add_format_options(p)
    p.add_argument("--fps", type=_positive_float, default=24.0, help="frames per second "
                   "(default 24)")
    p.add_argument("--start", type=finite_float, default=0.0,
                   help="time of frame 0, seconds after "
                   "load (default 0)")
    length = p.add_mutually_exclusive_group()
    length.add_argument("--duration", type=_positive_float,
                        help="seconds to render (default: the longest TimeSensor "
                             "cycleInterval, else 1)")
    length.add_argument("--frames", type=positive_int, help="number of frames (instead of "
                        "--duration)")
    p.add_argument("--jobs", type=positive_int, default=1, metavar="N",
                   help="render frames in N processes, this one included (default 1), each "
                        "on CPUs/N threads; workers start after the first two frames only "
                        "if the frames left would take this process more than twice a "
                        "worker's start-up (about 1 s, 3 s with JIT kernels; "
                        "X3DTRACE_WORKER_START=SECONDS overrides), else it renders them "
                        "alone and says so on stderr")
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="render frames on a dask.distributed cluster: tcp://HOST:PORT of a "
                        "running scheduler, or local:N to start N worker processes on this "
                        "machine (127.0.0.1 only); needs x3dtrace[cluster]. Each frame uses "
                        "--threads threads (default 1)")
    p.add_argument("--shared-path", action="store_true",
                   help="with --scheduler: workers read the scene and its Inline and texture "
                        "files at the same paths as here (a shared file system) instead of "
                        "receiving a copy with the tasks")
    p.add_argument("--resume", action="store_true",
                   help="keep frame files that already exist with this run's scene, time, "
                        "size and options in their metadata; render the others (frame "
                        "patterns only)")
    p.add_argument("--alpha", action="store_true",
                   help="RGBA, transparent where no surface is hit (PNG frames, .apng, .webp)")
    p.add_argument("-q", "--quiet", action="store_true",
                   help="no progress bar, no notes and no summary line")
    p.add_argument("--timings", action="store_true",
                   help="also print the mean time per frame of each render stage")
    p.set_defaults(func=run)
