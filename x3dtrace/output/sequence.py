"""Frame sequences: which times to render, in which processes, and where to write them.

    times  = frame_times(start, fps, frame_count(duration, fps))   # t_k = start + k/fps
    output = parse_output("frames/frame_%04d.png")                  # or anim.gif/.apng/.webp/.mp4
    report = render_sequence(job, times, output, jobs=2, resume=True)

Frame k is rendered at ``start + k/fps``, computed from k (never accumulated),
and each frame depends on its time alone (:mod:`x3dtrace.animation.values`), so frames
can be rendered in any order and in any process, and the pixels are the same bytes as
a serial run's.  ``scheduler=`` sends them to a dask.distributed cluster instead
(:mod:`x3dtrace.output.cluster`).

Worker processes (``jobs > 1``)
-------------------------------
``jobs`` counts the processes that render, this one included.  This process renders
the first frame, and the second, itself, on every CPU, and times them; it starts
``jobs - 1`` workers only if the frames left would take it more than PAYBACK (2) ×
the start-up of a worker (:data:`WORKER_START_S`, about 1 s measured;
:func:`workers_pay`), else it renders them all and says why (``note``).  The workers
are spawned once for the sequence; each loads the scene once and then renders frame
after frame, claiming the next one from a counter they share with this process,
which keeps rendering too: a worker still starting takes no frame from the others,
and none waits at the end for more than the frame it is on.  Threads: every CPU while
this process renders alone, ``max(1, cpus // jobs)`` in each process once a worker is
ready (:func:`share_threads`), unless the job's options fix them.

Writers
-------
* A pattern with one ``%d`` conversion (``frame_%04d.png``) writes one file per
  frame, named by k (0-based), each atomically (temporary name, then rename),
  so a frame file that exists is complete.  Its suffix says the format, as for a
  still (.png, .jpg, .webp, .tif, .exr: :data:`x3dtrace.output.image.FORMATS`, with
  the job's ``bit_depth`` and ``quality``), and each file carries the metadata of
  its render (:mod:`x3dtrace.output.metadata`): a frame file is the bytes
  ``render --time`` writes.  ``resume`` keeps the frames whose file exists with
  metadata matching the run (scene and its files' content, time, size, options
  digest, version: :data:`~x3dtrace.output.metadata.RESUME_KEYS`), renders the
  others again, and removes temporary files an interrupted run left behind.
* ``.gif``, ``.apng``, ``.webp`` (pillow) and ``.mp4`` (imageio-ffmpeg, the
  ``video`` extra) are written whole, atomically, once every frame is ready
  (mp4 streams frames in order as they arrive).  Frame durations are rounded
  so that frame k starts at round(k/fps) in the format's time unit, which keeps
  playback in step with the scene clock (GIF counts centiseconds).  A GIF's frames
  share one palette made from samples of every frame, and are dithered to it
  (:mod:`x3dtrace.output.palette`).
"""

from __future__ import annotations

import dataclasses
import math
import multiprocessing
import multiprocessing.connection
import os
import queue
import re
import signal
import sys
import threading
import time as _time
import traceback
import warnings
from pathlib import Path

import numpy as np

from x3dtrace.model.errors import X3DError, X3DWarning
from x3dtrace.output.frames import RenderedFrame
from x3dtrace.output.image import (
    ANIMATIONS,
    FORMATS,
    OutputSpec,
    atomic_write,
    output_spec,
    read_metadata,
    to_8bit_image,
    write_animation,
    write_still,
)

__all__ = ["AnimationFile", "FrameFiles", "SequenceJob", "SequenceReport", "check_output",
           "frame_count", "frame_times", "parse_output", "render_sequence", "share_threads",
           "worker_start_s", "workers_pay", "STAGES"]

#: The stages of RenderResult.timings that add up to a frame (cast and shade are summed
#: over the render's threads, so they can exceed the wall time spent tracing).
STAGES = ("evaluate", "flatten", "build", "rays", "cast", "shade", "total")

#: Container formats: file suffix → (pillow format or "mp4", supports alpha); the pillow
#: ones are :data:`x3dtrace.output.image.ANIMATIONS`, encoded there.
CONTAINERS = {**{suffix: (a.format, a.alpha) for suffix, a in ANIMATIONS.items()},
              ".mp4": ("mp4", False)}

MAX_FRAMES = 1_000_000


# -- which frames --------------------------------------------------------------------------
def _checked_fps(fps) -> float:
    fps = float(fps)
    if not (math.isfinite(fps) and fps > 0):
        raise X3DError(f"fps must be a finite number > 0, not {fps:g}")
    return fps


def _checked_count(n) -> int:
    n = int(n)
    if n > MAX_FRAMES:
        raise X3DError(f"{n} frames is more than the limit of {MAX_FRAMES}")
    return n


def frame_count(duration: float, fps: float) -> int:
    """Frames k >= 0 with k/fps < duration: 8 s at 24 fps is 192 frames (t = 0 … 7.958).

    A product duration·fps within 1e-9 of a whole number counts as that number,
    so 0.3 s at 10 fps is 3 frames, not 4.  At least one frame.
    """
    duration, fps = float(duration), _checked_fps(fps)
    if not (math.isfinite(duration) and duration > 0):
        raise X3DError(f"duration must be a finite number of seconds > 0, not {duration:g}")
    exact = duration * fps
    nearest = round(exact)
    n = nearest if abs(exact - nearest) <= 1e-9 * max(1.0, exact) else math.ceil(exact)
    return _checked_count(max(1, int(n)))


def frame_times(start: float, fps: float, count: int) -> list[float]:
    """[start + k/fps for k in range(count)]: each time from k, never accumulated."""
    start = float(start)
    if not math.isfinite(start):
        raise X3DError(f"start must be a finite time, not {start:g}")
    fps = _checked_fps(fps)
    count = _checked_count(count)              # --frames is held to the limit --duration is
    return [start + k / fps for k in range(count)]


# -- where they go -------------------------------------------------------------------------
_CONVERSION = re.compile(r"%(?:%|0?\d*d)")


@dataclasses.dataclass(frozen=True)
class FrameFiles:
    """One file per frame: ``pattern % k`` (printf ``%d``, e.g. ``frames/frame_%04d.png``),
    in the format of the pattern's suffix."""

    pattern: str

    def path(self, k: int) -> Path:
        return Path(self.pattern % k)


@dataclasses.dataclass(frozen=True)
class AnimationFile:
    """One animated file written whole: ``format`` is a pillow format name or "mp4"."""

    path: Path
    format: str
    alpha_ok: bool


def parse_output(target) -> FrameFiles | AnimationFile:
    """A frame pattern (``%d`` and a still suffix: .png, .jpg, .webp, .tif, .exr) or an
    animation file (.gif, .apng, .webp, .mp4).

    Raises X3DError with a one-line reason for anything else.
    """
    text = str(target)
    conversions = [m for m in _CONVERSION.findall(text) if m != "%%"]
    suffix = Path(text).suffix.lower()
    if conversions:
        if len(conversions) != 1:
            raise X3DError(f"output {text!r} has {len(conversions)} %d conversions; a frame "
                           "pattern needs exactly one, e.g. frames/frame_%04d.png")
        if suffix not in FORMATS:
            raise X3DError(f"output {text!r}: frame files need an image suffix, one of "
                           f"{', '.join(sorted(FORMATS))} (e.g. frames/frame_%04d.png)")
        try:
            text % 0
        except (TypeError, ValueError):
            raise X3DError(f"output {text!r} is not a valid frame pattern (use %d or %04d; "
                           "write a literal % as %%)") from None
        return FrameFiles(text)
    if suffix in CONTAINERS:
        fmt, alpha_ok = CONTAINERS[suffix]
        return AnimationFile(Path(text), fmt, alpha_ok)
    if suffix in FORMATS:
        raise X3DError(f"output {text!r}: frames need a numbered pattern such as "
                       f"frames/frame_%04d{suffix} (or use .apng, .gif, .webp or .mp4 for "
                       "one animated file)")
    raise X3DError(f"output {text!r}: use a frame pattern (frame_%04d.png) or a file "
                   "ending in .gif, .apng, .webp or .mp4")


def check_output(output: FrameFiles | AnimationFile, bit_depth: int | None = None,
                 quality: int | None = None, alpha: bool = False,
                 fps: float | None = None) -> OutputSpec | None:
    """The :class:`~x3dtrace.output.image.OutputSpec` of ``output``'s frame files (None
    for an animation file); an X3DError, before any work, for a bit depth, quality,
    alpha or frame duration (1/fps) the format does not take, or a missing optional
    package."""
    if isinstance(output, FrameFiles):
        return output_spec(output.pattern, bit_depth, quality, alpha)
    name = output.path
    container = ANIMATIONS.get(output.path.suffix.lower())
    if fps is not None and container is not None and fps > 0 and \
            1000.0 / fps > container.max_frame_ms:
        raise X3DError(f"cannot write {name}: at {fps:g} fps a frame lasts {1 / fps:g} s, "
                       f"longer than the {container.max_frame_ms / 1000:g} s a "
                       f"{output.path.suffix} frame can; use frame files or a higher --fps")
    if bit_depth not in (None, 8):
        raise X3DError(f"cannot write {name}: animation files hold 8 bits per channel; "
                       f"a bit depth of {bit_depth} needs frame files (frame_%04d.png, "
                       ".tif or .exr)")
    if quality is not None:
        suffix = output.path.suffix.lower()
        if not (suffix in ANIMATIONS and ANIMATIONS[suffix].quality):
            raise X3DError(f"cannot write {name}: a quality applies to .webp animations "
                           "and to .jpg or .webp frame files")
        output_spec(output.path, None, quality)      # the range check
    if alpha and not output.alpha_ok:
        raise X3DError(f"{output.path.suffix} has no alpha channel: use .apng, .webp "
                       "or frame files with --alpha")
    if output.format == "mp4":
        _load_imageio_ffmpeg()
    return None


def _load_imageio_ffmpeg():
    try:
        import imageio_ffmpeg
    except ImportError:
        raise X3DError("writing .mp4 needs imageio-ffmpeg: pip install x3dtrace[video]") from None
    return imageio_ffmpeg


def frame_durations_ms(count: int, fps: float, unit_ms: int = 1) -> list[int]:
    """Per-frame display times in ms, multiples of ``unit_ms``, so that frame k starts
    at round(k/fps) units: rounding never accumulates (24 fps in GIF: 40, 40, 50, …)."""
    starts = [round(k * 1000.0 / (fps * unit_ms)) for k in range(count + 1)]
    return [max(1, b - a) * unit_ms for a, b in zip(starts[:-1], starts[1:])]


def _write_animation(output: AnimationFile, frames: list, fps: float,
                     quality: int | None = None) -> None:
    """Write (h, w, 3|4) uint8 ``frames`` as ``output``'s container, frame k from k/fps."""
    suffix = next(s for s, a in ANIMATIONS.items() if a.format == output.format)
    unit_ms = ANIMATIONS[suffix].unit_ms
    write_animation(output.path, frames, frame_durations_ms(len(frames), fps, unit_ms),
                    suffix, quality)


def _encode_mp4(frames, fps: float, size: tuple[int, int], tmp: str) -> None:
    imageio_ffmpeg = _load_imageio_ffmpeg()
    width, height = size
    # yuv420p (what players accept) needs even sides: repeat the last column/row.
    ew, eh = width + width % 2, height + height % 2
    writer = imageio_ffmpeg.write_frames(tmp, (ew, eh), fps=fps, codec="libx264",
                                         pix_fmt_in="rgb24", pix_fmt_out="yuv420p",
                                         quality=None, macro_block_size=1,
                                         output_params=["-crf", "18", "-f", "mp4"])
    writer.send(None)
    try:
        for frame in frames:
            if (ew, eh) != (width, height):
                frame = np.pad(frame, ((0, eh - height), (0, ew - width), (0, 0)), mode="edge")
            writer.send(np.ascontiguousarray(frame[..., :3]))
    finally:
        writer.close()


# -- rendering one frame -------------------------------------------------------------------
@dataclasses.dataclass(frozen=True)
class SequenceJob:
    """What every frame shares (picklable: it is what a worker process receives).

    options : RenderOptions keywords other than spp (viewpoint, threads, …).  Without
        ``threads`` the sequence chooses: every CPU while one process renders, and
        ``max(1, cpus // jobs)`` in each of the ``jobs`` processes once workers run
        (:func:`share_threads`); the pixels do not depend on it.
    bit_depth, quality : of frame files, as :func:`x3dtrace.save` takes them (None: the
        format's default); ``quality`` also makes a .webp animation lossy.
    """

    scene: Path
    width: int
    height: int
    spp: int = 1
    options: dict = dataclasses.field(default_factory=dict)
    alpha: bool = False
    allow_outside: tuple = ()
    bit_depth: int | None = None
    quality: int | None = None


def share_threads(jobs: int, cpus: int | None = None) -> int:
    """Render threads for each of ``jobs`` processes sharing ``cpus`` (default
    :func:`x3dtrace.options.available_cpus`): max(1, cpus // jobs)."""
    if cpus is None:
        from x3dtrace.options import available_cpus

        cpus = available_cpus()
    return max(1, int(cpus) // max(1, int(jobs)))


class _FrameRenderer:
    """A loaded scene that renders frames of one job (in a worker, or in-process).

    output : (OutputSpec, metadata without the time) of the frame files it writes."""

    def __init__(self, job: SequenceJob, scene=None, output: tuple | None = None):
        from x3dtrace.scene import load

        if scene is None:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", X3DWarning)     # the parent showed them
                scene = load(job.scene, allow_outside=job.allow_outside)
        self.scene = scene
        self.job = job
        self.output = output or (OutputSpec(), None)

    def render(self, k: int, t: float, path: str | None, threads: int | None = None
               ) -> RenderedFrame:
        """Frame k at time t, written to ``path`` (or returned as an 8-bit image).

        threads : render threads when the job's options do not fix them.
        """
        job = self.job
        options = job.options
        if threads is not None and "threads" not in options:
            options = {**options, "threads": threads}
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", X3DWarning)
            result = self.scene.render_result(job.width, job.height, spp=job.spp, time=t,
                                              **options)
        messages = [(w.category, str(w.message)) for w in caught]
        alpha = result.alpha if job.alpha else None
        if path is not None:
            spec, meta = self.output
            write_still(path, result.color, spec, alpha,
                        None if meta is None else {**meta, "time": float(t)})
            image = None
        else:
            image = to_8bit_image(result.color, alpha)
        return RenderedFrame(k, t, image, dict(result.timings), messages)


# -- when workers pay ----------------------------------------------------------------------
#: Seconds a worker process costs before it adds frames: spawning the interpreter,
#: importing x3dtrace, loading the scene and its first frame's one-off work.  Measured
#: with tools/bench_jobs.py --startup on 2 CPUs (shared, load average 2 to 4): the first
#: frame of a worker arrives 0.5 to 1.2 s after it is started with the kernels compiled
#: ahead of time, 3 s when they come from numba's cache (WORKER_START_JIT_S, assumed when
#: this process has numba loaded).  ``X3DTRACE_WORKER_START`` (seconds) overrides both;
#: 0 starts workers for any sequence of two frames or more.
WORKER_START_S = 1.0
WORKER_START_JIT_S = 3.0
#: Workers start only when the frames left would take this process, alone, more than
#: PAYBACK × the start-up of a worker.
PAYBACK = 2.0


def worker_start_s() -> float:
    """The assumed start-up of a worker: ``X3DTRACE_WORKER_START`` if set, else
    WORKER_START_JIT_S if this process compiled or loaded kernels with numba (a worker
    will too), else WORKER_START_S."""
    setting = _worker_start_setting()
    if setting is not None:
        return setting
    return WORKER_START_JIT_S if "numba" in sys.modules else WORKER_START_S


def _worker_start_setting() -> float | None:
    text = os.environ.get("X3DTRACE_WORKER_START", "").strip()
    if not text:
        return None
    try:
        value = float(text)
    except ValueError:
        value = -1.0
    if not (math.isfinite(value) and value >= 0):
        raise X3DError(f"X3DTRACE_WORKER_START={text!r}: want a number of seconds >= 0")
    return value


def workers_pay(frames_left: int, frame_s: float, start_s: float) -> bool:
    """Whether starting workers pays: the ``frames_left`` frames at ``frame_s`` seconds
    each (this process, every CPU) take more than PAYBACK × ``start_s``.

    While a worker starts, this process keeps rendering, so starting one costs about the
    CPU its start-up takes from this process, and it gains once it renders: on 2 CPUs two
    1-thread processes render a frame of the course's danca about 1.6× as fast as one
    2-thread process (the evaluate, flatten, build and PNG steps of a frame run on one
    thread).  With that speed-up the break-even is near 2 × start-up, as measured
    (tools/bench_jobs.py, danca at 320×240, workers forced): they lose at 24 frames
    (about 1.1 s of frames for one process), break even near 48 (2.2 s) and gain at 96.
    """
    return frames_left >= 1 and frames_left * frame_s > PAYBACK * start_s


# -- worker processes ----------------------------------------------------------------------
# Worker process state: whether it is rendering (a SIGTERM then unwinds the frame).
_BUSY = False


def _on_worker_sigterm(signum, frame):
    if _BUSY:
        raise KeyboardInterrupt           # unwind: atomic_write removes its temporary file
    os._exit(128 + signum)


def _watch_parent(parent: int) -> None:
    while os.getppid() == parent:
        _time.sleep(0.5)
    os._exit(1)                           # the parent died (even by SIGKILL): stop


def _claim(counter, count: int) -> int | None:
    """Take the next unclaimed frame: its index into the items, or None when none is left."""
    with counter.get_lock():
        i = counter.value
        if i >= count:
            return None
        counter.value = i + 1
        return i


def _worker_main(job: SequenceJob, items: list, counter, conn, parent: int,
                 threads: int, output: tuple | None = None) -> None:
    """A worker process: load the scene once, then render frames claimed from ``counter``
    until none is left, sending each back on ``conn`` ("ready", "frame", "error", "done")."""
    global _BUSY
    signal.signal(signal.SIGINT, signal.SIG_IGN)           # Ctrl-C is the parent's to handle
    signal.signal(signal.SIGTERM, _on_worker_sigterm)
    if os.getppid() != parent:
        os._exit(1)                       # the parent died while this worker was starting
    threading.Thread(target=_watch_parent, args=(parent,), daemon=True).start()
    try:
        renderer = _FrameRenderer(job, output=output)
        conn.send(("ready", None))
        while (i := _claim(counter, len(items))) is not None:
            _BUSY = True
            try:
                frame = renderer.render(*items[i], threads=threads)
            finally:
                _BUSY = False
            conn.send(("frame", frame))
        conn.send(("done", None))
    except KeyboardInterrupt:
        os._exit(143)
    except X3DError as exc:
        conn.send(("error", str(exc)))                  # one line, as a serial run says it
    except Exception as exc:                # noqa: BLE001 - the parent raises it
        _send_crash(conn, exc)


def _send_crash(conn, exc: Exception) -> None:
    """Send ``exc`` to the parent (an OSError such as a full disk stays itself); one that
    does not pickle goes as a RuntimeError with the worker's traceback."""
    text = traceback.format_exc().rstrip()
    for value in (exc, RuntimeError(f"a worker process failed:\n{text}")):
        try:
            conn.send(("crash", value))
            return
        except OSError:
            return                                      # the parent is gone
        except Exception:                   # noqa: BLE001, S112 - did not pickle: the text
            continue


def _pool_context():
    """"spawn": each worker is a fresh interpreter and a direct child of this process, so
    it sees this process die (its parent pid changes) and nothing is inherited from a
    process with threads.  Each worker pays for importing x3dtrace once."""
    return multiprocessing.get_context("spawn")


class _Workers:
    """``count`` worker processes rendering ``items`` from index ``start`` on, next to this
    process: every process claims the next frame from one shared counter when it is free,
    so a worker still starting takes nothing from the others, and frames are rendered in
    about k order.  A thread of this process receives what the workers send (so a worker
    never waits for this process to finish a frame) into :attr:`events`."""

    def __init__(self, job: SequenceJob, items: list, start: int, count: int, threads: int,
                 output: tuple | None = None):
        ctx = _pool_context()
        self.count = len(items)
        self.counter = ctx.Value("q", start)
        self.events: queue.SimpleQueue = queue.SimpleQueue()
        self.processes, self.conns = [], []
        self.started = _time.perf_counter()
        try:
            for w in range(count):
                receive, send = ctx.Pipe(duplex=False)
                process = ctx.Process(target=_worker_main, name=f"x3dtrace-worker-{w}",
                                      args=(job, items, self.counter, send, os.getpid(),
                                            threads, output), daemon=True)
                self.conns.append(receive)
                process.start()
                send.close()
                self.processes.append(process)
        except BaseException:
            self.close()
            raise
        self._receiver = threading.Thread(target=self._receive, daemon=True)
        self._receiver.start()

    def claim(self) -> int | None:
        return _claim(self.counter, self.count)

    def _receive(self) -> None:
        live = {conn: w for w, conn in enumerate(self.conns)}
        while live:
            try:
                ready = multiprocessing.connection.wait(list(live))
            except OSError:                             # closed under us: shutting down
                return
            for conn in ready:
                try:
                    kind, value = conn.recv()
                except (EOFError, OSError):             # the worker exited
                    kind, value = "gone", None
                except Exception as exc:    # noqa: BLE001 - a message that does not unpickle
                    kind, value = "crash", exc
                w = live[conn] if kind != "gone" else live.pop(conn)
                self.events.put((w, kind, value, _time.perf_counter()))

    def next_event(self, block: bool):
        """(worker, kind, value, arrival time), or None (not blocking, nothing there)."""
        while True:
            try:
                return self.events.get(timeout=0.25) if block else self.events.get_nowait()
            except queue.Empty:
                if not block:
                    return None

    def exit_code(self, w: int) -> str:
        process = self.processes[w]
        process.join(timeout=1)
        return "unknown" if process.exitcode is None else str(process.exitcode)

    def close(self) -> None:
        """Stop the workers (SIGTERM: one rendering removes its temporary file) and wait."""
        for process in self.processes:
            if process.is_alive():
                process.terminate()
        for process in self.processes:
            process.join(timeout=10)
            if process.is_alive():
                process.kill()
                process.join()
        receiver = getattr(self, "_receiver", None)
        if receiver is not None:
            receiver.join(timeout=5)
        for conn in self.conns:
            conn.close()


def _parallel(renderer: _FrameRenderer, job: SequenceJob, items: list, start: int,
              count: int, jobs: int, stats: dict):
    """Render items[start:] in this process and ``count`` workers; yield frames as they
    come.  This process renders on every CPU until a worker is ready, then on its share."""
    full, share = share_threads(1), share_threads(jobs)
    workers = _Workers(job, items, start, count, share, renderer.output)
    stats["workers"] = count
    done, ready, ended = start, set(), set()

    def handle(event):
        """The frame an event brings, or None; raises for a worker's error or death."""
        nonlocal done
        w, kind, value, when = event
        if kind == "frame":
            done += 1
            stats["worker_frames"] += 1
            stats.setdefault("worker_first", when - workers.started)
            return value
        if kind == "ready":
            ready.add(w)
            stats.setdefault("worker_ready", when - workers.started)
        elif kind == "done":
            ended.add(w)
        elif kind == "error":
            raise X3DError(value)
        elif kind == "crash":
            raise value
        elif kind == "gone" and w not in ended and done < len(items):
            hint = "" if w in ready else ("; a script that renders with jobs > 1 must do it "
                                          "under if __name__ == '__main__'")
            raise X3DError(f"a worker process stopped unexpectedly (exit code "
                           f"{workers.exit_code(w)}){hint}")
        return None

    try:
        while done < len(items):
            while (event := workers.next_event(block=False)) is not None:
                if (frame := handle(event)) is not None:    # what arrived meanwhile
                    yield frame
            if done >= len(items):
                break
            i = workers.claim()
            if i is not None:
                frame = renderer.render(*items[i], threads=share if ready else full)
                done += 1
                yield frame
            elif (frame := handle(workers.next_event(block=True))) is not None:
                yield frame                             # the rest is on the workers
    finally:
        workers.close()


# -- the sequence --------------------------------------------------------------------------
@dataclasses.dataclass
class SequenceReport:
    """What a sequence run did.

    frames : frames in the sequence; rendered / skipped (resume) counts
    wall : seconds from the start (worker start-up included) to the last write
    first : seconds until the first frame was rendered (start-up + one frame)
    timings : per stage (STAGES), seconds summed over the rendered frames
    workers : worker processes started (0: this process rendered every frame)
    worker_frames : frames the workers rendered (the rest were rendered here)
    worker_ready, worker_first : seconds from starting the workers until the first had
        loaded the scene, and until the first frame of a worker arrived (0.0: none)
    """

    frames: int
    rendered: int
    skipped: int
    wall: float
    timings: dict
    first: float = 0.0
    workers: int = 0
    worker_frames: int = 0
    worker_ready: float = 0.0
    worker_first: float = 0.0

    def per_frame(self) -> dict:
        """Mean seconds per rendered frame for each stage."""
        n = max(1, self.rendered)
        return {k: v / n for k, v in self.timings.items()}


def _is_current(path: Path, expected: dict) -> bool:
    """An existing frame file (written atomically, so whole) whose metadata says it is the
    frame ``expected`` describes (:func:`x3dtrace.output.metadata.matches`)."""
    from x3dtrace.output.metadata import matches

    if not path.is_file():
        return False
    try:
        return matches(read_metadata(path), expected)
    except X3DError:
        return False


def _remove_stale_parts(output: FrameFiles, count: int) -> None:
    """Delete temporary files (``.frame_0003.png.*.part``) an interrupted run left."""
    folders: dict[Path, set[str]] = {}
    for k in range(count):
        p = output.path(k)
        folders.setdefault(p.parent, set()).add(p.name)
    for folder, names in folders.items():
        if not folder.is_dir():
            continue
        for entry in folder.iterdir():
            name = entry.name
            if name.startswith(".") and name.endswith(".part"):
                target = name[1:].rsplit(".", 2)[0]
                if target in names:
                    entry.unlink(missing_ok=True)


class _Progress:
    """tqdm on stderr when available; else a one-line counter with ETA.  Off unless enabled."""

    def __init__(self, total: int, enabled: bool, desc: str = "frames"):
        self.total, self.done, self.enabled = total, 0, enabled and total > 0
        self._bar = None
        self._t0 = _time.perf_counter()
        if not self.enabled:
            return
        try:
            from tqdm import tqdm
        except ImportError:
            return
        self._bar = tqdm(total=total, unit="frame", desc=desc, file=sys.stderr,
                         dynamic_ncols=True, leave=False)

    def update(self) -> None:
        self.done += 1
        if not self.enabled:
            return
        if self._bar is not None:
            self._bar.update(1)
            return
        elapsed = _time.perf_counter() - self._t0
        eta = elapsed / self.done * (self.total - self.done)
        print(f"\rframe {self.done}/{self.total}  {self.done / elapsed:.2f} frames/s  "
              f"ETA {eta:.0f} s ", end="", file=sys.stderr, flush=True)

    def write(self, line: str, sink) -> None:
        """Call ``sink(line)`` without breaking the bar's line."""
        if self._bar is not None:
            with self._bar.external_write_mode(file=sys.stderr):
                sink(line)
            return
        if self.enabled and self.done:
            print(file=sys.stderr)                      # end the counter's line
        sink(line)

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()
        elif self.enabled:
            print(file=sys.stderr)


def _emit(messages: list, seen: set) -> None:
    """Re-issue a frame's warnings, each text once per sequence (not once per frame)."""
    for category, message in messages:
        if (category, message) not in seen:
            seen.add((category, message))
            warnings.warn(category(message), stacklevel=2)


def _results(job: SequenceJob, items: list, jobs: int, scene, scheduler=None,
             shared_path: bool = False, start_s: float | None = None, note=None,
             stats: dict | None = None, output: tuple | None = None):
    """Yield rendered frames as they complete (serial: in order).

    jobs > 1: this process renders the first frame, and the second, on every CPU; after
    each it starts ``jobs - 1`` workers only if :func:`workers_pay` for the frames left
    at the fastest time so far (else it says so through ``note`` and goes on alone).
    start_s == 0 starts them before the first frame.
    """
    stats = {} if stats is None else stats
    stats.setdefault("worker_frames", 0)
    if scheduler is not None and items:
        from x3dtrace.output.cluster import frame_results

        yield from frame_results(job, items, scene, scheduler, shared_path=shared_path,
                                 output=output)
        return
    renderer = _FrameRenderer(job, scene, output)
    full = share_threads(1)
    i = 0
    if jobs > 1 and items:
        if start_s is None:
            start_s = _worker_start_setting()           # None: decided after a frame
        fastest = math.inf
        gain = start_s == 0 and len(items) > 1
        while not gain and i < min(2, len(items)):
            t0 = _time.perf_counter()
            frame = renderer.render(*items[i], threads=full)
            fastest = min(fastest, _time.perf_counter() - t0)
            i += 1
            yield frame
            if start_s is None:                         # the kernels are loaded now
                start_s = worker_start_s()
            if not workers_pay(len(items) - i, fastest, start_s):
                if note is not None:
                    n = len(items)
                    note(f"--jobs {jobs}: {n} frame{'s are' if n != 1 else ' is'} too few to "
                         f"gain from workers ({fastest * 1000:.0f} ms a frame here, about "
                         f"{start_s:g} s to start a worker); rendering serially")
                break
            gain = i >= 2
        if gain:
            yield from _parallel(renderer, job, items, i, min(jobs - 1, len(items) - i), jobs,
                                 stats)
            return
    for item in items[i:]:
        yield renderer.render(*item, threads=full)


def render_sequence(job: SequenceJob, times, output: FrameFiles | AnimationFile, *,
                    fps: float = 24.0, jobs: int = 1, resume: bool = False,
                    progress: bool = False, scene=None, scheduler=None,
                    shared_path: bool = False, worker_start: float | None = None,
                    note=None) -> SequenceReport:
    """Render frame k at ``times[k]`` for every k and write them to ``output``.

    fps : frames per second of the playback (animation files' frame durations).
    jobs : processes rendering frames, this one included: up to ``jobs - 1`` workers
        are spawned for the whole sequence, each loading the scene once, and every
        process takes the next frame when it is free.  This process renders the first
        two frames itself and starts the workers only if the frames left would take it
        more than PAYBACK (2) × ``worker_start`` seconds (:func:`workers_pay`); else it
        renders them all and tells ``note``.  A script calling this with jobs > 1
        needs the usual ``if __name__ == "__main__":`` guard (workers are spawned).
    worker_start : the start-up a worker is assumed to cost, seconds (default
        :func:`worker_start_s`: ``X3DTRACE_WORKER_START``, else WORKER_START_S, 1 s, or
        WORKER_START_JIT_S, 3 s, with the kernels from numba's cache); 0 starts workers
        before the first frame.
    note : called with one line of text when jobs > 1 renders serially (the CLI prints
        it on stderr).
    scene : the loaded ``job.scene`` if the caller has it (else it is loaded here, so
        load errors and warnings come once, before any frame).
    resume : keep frame files that exist with metadata matching this run (FrameFiles
        only; :data:`x3dtrace.output.metadata.RESUME_KEYS`), render the others.
    progress : show a progress bar with ETA on stderr.
    scheduler : render on a dask.distributed cluster instead (:mod:`x3dtrace.output.cluster`,
        the ``cluster`` extra): ``"tcp://HOST:PORT"``, ``"local:N"`` or a
        ``distributed.Client``; the frames are the same bytes.  Not with jobs > 1.
    shared_path : with a scheduler, workers read the scene's files at the same paths
        (a shared file system) instead of receiving them with the tasks.
    Raises X3DError for bad options or a scene error in any frame.
    """
    from x3dtrace.output.metadata import render_metadata
    from x3dtrace.scene import load

    if scheduler is not None and jobs > 1:
        raise X3DError("jobs > 1 and a scheduler exclude each other (local:N starts N "
                       "worker processes)")
    if shared_path and scheduler is None:
        raise X3DError("shared_path applies to a cluster: it needs a scheduler")
    if scheduler is not None:
        from x3dtrace.output.cluster import check_scheduler

        check_scheduler(scheduler)      # a bad address or no dask: fail before rendering
    if isinstance(output, AnimationFile) and resume:
        raise X3DError(f"--resume needs frame files (a %d pattern): {output.path} is "
                       "written whole at the end")
    spec = check_output(output, job.bit_depth, job.quality, job.alpha, fps)  # before work
    times = [float(t) for t in times]
    if scene is None:                   # here, so errors and warnings come once, up front
        scene = load(job.scene, allow_outside=job.allow_outside)
    job = dataclasses.replace(job, scene=Path(job.scene).resolve(),
                              allow_outside=tuple(str(Path(d).resolve())
                                                  for d in job.allow_outside))
    size = (job.width, job.height)
    files = None
    if spec is not None:
        files = (spec, render_metadata(scene, job.width, job.height, spp=job.spp, time=None,
                                       options=job.options, spec=spec, alpha=job.alpha))
    todo = list(range(len(times)))
    if isinstance(output, FrameFiles):
        if resume:
            todo = [k for k in todo
                    if not _is_current(output.path(k), {**files[1], "time": times[k]})]
            _remove_stale_parts(output, len(times))
        for folder in {output.path(k).parent for k in todo}:
            folder.mkdir(parents=True, exist_ok=True)
        items = [(k, times[k], str(output.path(k).resolve())) for k in todo]
    else:
        items = [(k, times[k], None) for k in todo]

    totals = dict.fromkeys(STAGES, 0.0)
    first = []
    seen: set = set()
    bar = _Progress(len(items), progress)
    t0 = _time.perf_counter()

    def collect(frames):
        for frame in frames:
            _emit(frame.warnings, seen)
            for stage in STAGES:
                totals[stage] += frame.timings.get(stage, 0.0)
            bar.update()
            if not first:
                first.append(_time.perf_counter() - t0)
            yield frame

    stats = {"workers": 0, "worker_frames": 0}
    say = None if note is None else (lambda line: bar.write(line, note))
    results = _results(job, items, jobs, scene, scheduler, shared_path, worker_start, say,
                       stats, files)
    try:
        stream = collect(results)
        if isinstance(output, FrameFiles):
            for _ in stream:
                pass
        elif output.format == "mp4":
            atomic_write(output.path, lambda tmp: _encode_mp4(_in_order(stream), fps, size, tmp))
        else:
            _write_animation(output, list(_in_order(stream)), fps, job.quality)
    except BaseException:
        results.close()                 # stops the workers (they remove their own
        if isinstance(output, FrameFiles):      # temporaries; a terminated one may not)
            _remove_stale_parts(output, len(times))
        raise
    finally:
        results.close()
        bar.close()
    return SequenceReport(len(times), len(items), len(times) - len(items),
                          _time.perf_counter() - t0, totals, first[0] if first else 0.0,
                          stats["workers"], stats["worker_frames"],
                          stats.get("worker_ready", 0.0), stats.get("worker_first", 0.0))


def _in_order(frames):
    """Images of out-of-order frames, released in k order as soon as each is next."""
    waiting, next_k = {}, 0
    for frame in frames:
        waiting[frame.k] = frame.image
        while next_k in waiting:
            yield waiting.pop(next_k)
            next_k += 1
    if waiting:
        raise RuntimeError(f"frames missing from the sequence before {min(waiting)}")
