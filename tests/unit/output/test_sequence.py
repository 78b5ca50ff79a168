"""Frame sequences (x3dtrace.output.sequence): frame times, outputs, parallel jobs, resume, writers.

Scenes are rendered tiny (24×18 or so, 1 sample per pixel) and for a few frames.
"""

import math
import multiprocessing
import os
import signal
import sys
import time
import warnings

import numpy as np
import pytest
from PIL import Image

import x3dtrace
from tests.conftest import ROOT, course, requires_shared, x3d
from x3dtrace import X3DError, X3DWarning
from x3dtrace.geometry import tessellate
from x3dtrace.output.sequence import (
    STAGES,
    AnimationFile,
    FrameFiles,
    SequenceJob,
    frame_count,
    frame_durations_ms,
    frame_times,
    parse_output,
    render_sequence,
    share_threads,
    workers_pay,
)

SPLINE = ROOT / "scenes" / "spline.x3d"
W, H = 24, 18


def job(scene=SPLINE, **kw):
    kw.setdefault("spp", 1)
    kw.setdefault("options", {"threads": 1})
    return SequenceJob(scene, W, H, **kw)


def pngs(folder):
    return {p.name: p.read_bytes() for p in sorted(folder.glob("*.png"))}


# -- frame times ---------------------------------------------------------------------------
@pytest.mark.parametrize("duration, fps, n", [(8, 24, 192), (0.3, 10, 3), (0.25, 24, 6),
                                              (1, 29.97, 30), (0.01, 24, 1), (2.5, 1, 3),
                                              (1 / 3, 3, 1), (10, 0.5, 5)])
def test_frame_count_is_the_frames_before_the_end(duration, fps, n):
    assert frame_count(duration, fps) == n


@pytest.mark.parametrize("duration, fps", [(0, 24), (-1, 24), (1, 0), (1, -5),
                                           (math.inf, 24), (1, math.nan)])
def test_frame_count_rejects_bad_values(duration, fps):
    with pytest.raises(X3DError):
        frame_count(duration, fps)


def test_frame_times_are_start_plus_k_over_fps_never_accumulated():
    times = frame_times(0.0, 10, 31)
    assert times == [k / 10 for k in range(31)]
    assert times[10] == 1.0 and times[30] == 3.0
    accumulated = 0.0
    for _ in range(10):
        accumulated += 0.1
    assert accumulated != 1.0                     # what a running sum would have given
    start = 1.7
    assert frame_times(start, 24, 192) == [start + k / 24 for k in range(192)]
    assert frame_times(start, 24, 192)[96] == start + 4.0


def test_gif_and_apng_durations_never_drift():
    d = frame_durations_ms(192, 24, unit_ms=10)   # GIF: centiseconds
    assert set(d) == {40, 50} and sum(d) == 8000
    for k in range(193):                          # frame k starts at round(k/fps) cs
        assert sum(d[:k]) == 10 * round(k * 100 / 24)
    assert sum(frame_durations_ms(30, 29.97)) == round(30 * 1000 / 29.97)
    assert frame_durations_ms(3, 1000, unit_ms=10) == [10, 10, 10]   # never 0


# -- outputs -------------------------------------------------------------------------------
@pytest.mark.parametrize("text, kind", [
    ("frames/frame_%04d.png", FrameFiles), ("f%d.png", FrameFiles),
    ("100%%/f_%03d.png", FrameFiles), ("a.gif", AnimationFile), ("a.APNG", AnimationFile),
    ("out/a.webp", AnimationFile), ("a.mp4", AnimationFile)])
def test_parse_output_kinds(text, kind):
    assert isinstance(parse_output(text), kind)


def test_frame_pattern_names_frames_from_zero():
    out = parse_output("frames/frame_%04d.png")
    assert str(out.path(0)) == "frames/frame_0000.png"
    assert str(out.path(191)) == "frames/frame_0191.png"
    assert str(parse_output("100%%/f_%03d.png").path(7)) == "100%/f_007.png"


@pytest.mark.parametrize("text, message", [
    ("frame.png", r"numbered pattern such as frames/frame_%04d\.png"),
    ("f_%04d_%04d.png", r"has 2 %d conversions"),
    ("f_%04d.bmp", r"frame files need an image suffix, one of \.exr, .*\.webp"),
    ("f_%04d", r"frame files need an image suffix"),
    ("frame.tif", r"numbered pattern such as frames/frame_%04d\.tif"),
    ("movie.avi", r"\.gif, \.apng, \.webp or \.mp4"),
    ("f_%s_%d.png", r"not a valid frame pattern"),
])
def test_parse_output_rejects(text, message):
    with pytest.raises(X3DError, match=message):
        parse_output(text)


# -- rendering -----------------------------------------------------------------------------
def test_frames_are_the_stills_at_their_times(tmp_path):
    times = frame_times(0.5, 2, 4)
    report = render_sequence(job(), times, FrameFiles(str(tmp_path / "f_%02d.png")), fps=2)
    assert (report.frames, report.rendered, report.skipped) == (4, 4, 0)
    for k, t in enumerate(times):       # the file render --time writes, metadata included
        x3dtrace.render_many([SPLINE], tmp_path / "still.png", W, H, spp=1, time=t, threads=1)
        assert (tmp_path / f"f_{k:02d}.png").read_bytes() == (tmp_path / "still.png").read_bytes()
    assert len({(tmp_path / f"f_{k:02d}.png").read_bytes() for k in range(4)}) == 4


def parent_waits_for_workers(monkeypatch, folder, frames=1):
    """Patch this process's frame renderer so that each frame after its first waits until
    the workers (spawned: they render unpatched) wrote ``frames`` files more than it did.
    Returns the list of the frames this process rendered."""
    from x3dtrace.output import sequence

    original = sequence._FrameRenderer.render
    mine = []

    def render(self, k, t, path, threads=None):
        deadline = time.monotonic() + 60
        while mine and len(list(folder.glob("*.png"))) - len(mine) < frames:
            assert time.monotonic() < deadline, "no worker rendered a frame in 60 s"
            time.sleep(0.01)
        mine.append(k)
        return original(self, k, t, path, threads)

    monkeypatch.setattr(sequence._FrameRenderer, "render", render)
    return mine


def test_parallel_jobs_give_the_same_bytes_as_a_serial_run(tmp_path, monkeypatch):
    times = frame_times(0.0, 3, 7)
    render_sequence(job(), times, FrameFiles(str(tmp_path / "serial" / "f_%02d.png")))
    mine = parent_waits_for_workers(monkeypatch, tmp_path / "jobs", frames=2)
    # no threads in the options: every CPU here until the worker is ready, then a share
    report = render_sequence(job(options={}), times,
                             FrameFiles(str(tmp_path / "jobs" / "f_%02d.png")), jobs=2,
                             worker_start=0)
    assert report.rendered == 7
    # one worker process for the whole sequence, and it rendered several frames
    assert report.workers == 1 and report.worker_frames >= 2
    assert report.worker_frames + len(mine) == 7
    assert 0 < report.worker_ready <= report.worker_first
    serial, parallel = pngs(tmp_path / "serial"), pngs(tmp_path / "jobs")
    assert len(serial) == 7 and serial == parallel


def test_parallel_animation_file_is_in_frame_order(tmp_path):
    times = frame_times(0.0, 2, 6)
    render_sequence(job(), times, parse_output(tmp_path / "serial.apng"), fps=2)
    report = render_sequence(job(), times, parse_output(tmp_path / "jobs.apng"), fps=2,
                             jobs=2, worker_start=0)
    assert report.workers == 1
    assert (tmp_path / "serial.apng").read_bytes() == (tmp_path / "jobs.apng").read_bytes()


def run_worker(monkeypatch, job_, items, start=0):
    """Run a worker's loop in this process (no signal handlers, no parent watch): the
    messages it sent, and the shared counter after."""
    from x3dtrace.output import sequence

    monkeypatch.setattr(sequence.signal, "signal", lambda *a: None)
    monkeypatch.setattr(sequence, "_watch_parent", lambda parent: None)
    ctx = multiprocessing.get_context("spawn")
    counter = ctx.Value("q", start)
    receive, send = ctx.Pipe(duplex=False)
    sequence._worker_main(job_, items, counter, send, os.getppid(), 1)
    send.close()
    messages = []
    while True:
        try:
            messages.append(receive.recv())
        except EOFError:                                # all read: the sender is closed
            return messages, counter.value


def test_a_worker_loads_the_scene_once_and_renders_frame_after_frame(tmp_path, monkeypatch):
    import x3dtrace.scene

    loads = []
    real = x3dtrace.scene.load
    monkeypatch.setattr(x3dtrace.scene, "load", lambda *a, **kw: loads.append(a) or real(*a, **kw))
    items = [(k, t, str(tmp_path / f"{k}.png")) for k, t in enumerate(frame_times(0, 3, 5))]
    messages, counter = run_worker(monkeypatch, job(), items, start=1)   # 0 taken elsewhere
    assert [kind for kind, _ in messages] == ["ready"] + ["frame"] * 4 + ["done"]
    assert [value.k for kind, value in messages if kind == "frame"] == [1, 2, 3, 4]
    assert len(loads) == 1 and counter == 5
    assert sorted(p.name for p in tmp_path.glob("*.png")) == ["1.png", "2.png", "3.png", "4.png"]


def test_a_worker_sends_a_scene_error_as_one_line(tmp_path, monkeypatch):
    bad = job(options={"threads": 1, "viewpoint": "nowhere"})
    with pytest.raises(X3DError) as serial_error:
        render_sequence(bad, [0.0], FrameFiles(str(tmp_path / "s_%d.png")))
    messages, _ = run_worker(monkeypatch, bad, [(0, 0.0, str(tmp_path / "w_0.png"))])
    assert messages == [("ready", None), ("error", str(serial_error.value))]
    assert not list(tmp_path.glob("w_*"))


def test_a_worker_that_dies_is_an_error_not_a_hang(tmp_path, monkeypatch):
    from x3dtrace.output import sequence

    original = sequence._FrameRenderer.render

    def render(self, k, t, path, threads=None):
        for child in multiprocessing.active_children():
            if child.name.startswith("x3dtrace-worker"):
                os.kill(child.pid, signal.SIGKILL)
                child.join(10)
        return original(self, k, t, path, threads)

    monkeypatch.setattr(sequence._FrameRenderer, "render", render)
    with pytest.raises(X3DError, match=r"a worker process stopped unexpectedly \(exit code -9"):
        render_sequence(job(), frame_times(0, 4, 8), FrameFiles(str(tmp_path / "f_%d.png")),
                        jobs=2, worker_start=0)
    assert not list(tmp_path.glob(".*.part"))
    assert not [p for p in multiprocessing.active_children() if p.is_alive()
                and p.name.startswith("x3dtrace-worker")]


# -- when workers pay -----------------------------------------------------------------------
@pytest.mark.parametrize("left, frame_s, start_s, pays", [
    (3, 0.06, 1.0, False),          # 0.18 s of frames against 1 s of start-up
    (33, 0.06, 1.0, False),         # 1.98 s: not twice the start-up
    (34, 0.06, 1.0, True),          # 2.04 s
    (190, 0.06, 1.0, True),         # danca's 192 frames
    (10, 0.5, 3.0, False),          # 5 s against 2 × 3 s
    (0, 1.0, 0.0, False),           # nothing left
    (1, 0.001, 0.0, True)])         # start-up 0: any frame left
def test_workers_start_when_the_frames_left_take_twice_their_start_up(left, frame_s, start_s,
                                                                       pays):
    assert workers_pay(left, frame_s, start_s) is pays


@pytest.mark.parametrize("jobs, cpus, threads", [(1, 2, 2), (2, 2, 1), (3, 2, 1), (2, 8, 4),
                                                 (3, 8, 2), (1, 1, 1)])
def test_threads_share_out_the_cpus(jobs, cpus, threads):
    assert share_threads(jobs, cpus) == threads


def test_a_sequence_too_short_to_gain_renders_serially_and_says_so(tmp_path, monkeypatch):
    monkeypatch.delenv("X3DTRACE_WORKER_START", raising=False)
    times = frame_times(0.0, 4, 4)
    notes = []
    report = render_sequence(job(), times, FrameFiles(str(tmp_path / "jobs" / "f_%d.png")),
                             jobs=2, note=notes.append)
    assert (report.rendered, report.workers, report.worker_frames) == (4, 0, 0)
    assert len(notes) == 1
    assert notes[0].startswith("--jobs 2: 4 frames are too few to gain from workers (")
    assert notes[0].endswith("; rendering serially")
    render_sequence(job(), times, FrameFiles(str(tmp_path / "serial" / "f_%d.png")),
                    note=notes.append)
    assert len(notes) == 1                                      # serial was asked: no note
    assert pngs(tmp_path / "jobs") == pngs(tmp_path / "serial")


def test_the_worker_start_up_can_be_set(tmp_path, monkeypatch):
    monkeypatch.setenv("X3DTRACE_WORKER_START", "0")
    report = render_sequence(job(), frame_times(0.0, 4, 3), FrameFiles(str(tmp_path / "%d.png")),
                             jobs=2)
    assert report.workers == 1
    monkeypatch.setenv("X3DTRACE_WORKER_START", "soon")
    with pytest.raises(X3DError, match="X3DTRACE_WORKER_START='soon': want a number"):
        render_sequence(job(), [0.0, 1.0], FrameFiles(str(tmp_path / "%d.png")), jobs=2)


def test_resume_skips_complete_frames_and_redoes_the_rest(tmp_path, monkeypatch):
    out = FrameFiles(str(tmp_path / "f_%02d.png"))
    times = frame_times(0.0, 2, 6)
    render_sequence(job(), times, out)
    reference = pngs(tmp_path)
    (tmp_path / "f_02.png").unlink()                                    # never written
    Image.new("RGB", (5, 5)).save(tmp_path / "f_04.png")                # another render's
    (tmp_path / ".f_03.png.abc123.part").write_bytes(b"half a frame")   # a killed write
    (tmp_path / ".other.png.x.part").write_bytes(b"not ours")
    rendered = []
    from x3dtrace.output import sequence

    original = sequence._FrameRenderer.render

    def spy(self, k, t, path, threads=None):
        rendered.append(k)
        return original(self, k, t, path, threads)

    monkeypatch.setattr(sequence._FrameRenderer, "render", spy)
    report = render_sequence(job(), times, out, resume=True)
    assert rendered == [2, 4]
    assert (report.rendered, report.skipped) == (2, 4)
    assert pngs(tmp_path) == reference
    assert not (tmp_path / ".f_03.png.abc123.part").exists()
    assert (tmp_path / ".other.png.x.part").exists()
    report = render_sequence(job(), times, out, resume=True)
    assert (report.rendered, report.skipped) == (0, 6)


def test_resume_redoes_frames_of_another_mode(tmp_path):
    out = FrameFiles(str(tmp_path / "f_%d.png"))
    render_sequence(job(), [0.0, 1.0], out)
    report = render_sequence(job(alpha=True), [0.0, 1.0], out, resume=True)
    assert report.rendered == 2
    with Image.open(tmp_path / "f_0.png") as im:
        assert im.mode == "RGBA"


@pytest.mark.parametrize("suffix, exact", [(".apng", True), (".webp", True), (".gif", False)])
def test_animation_files_hold_the_frames(tmp_path, suffix, exact):
    times = frame_times(0.0, 2, 5)
    render_sequence(job(), times, FrameFiles(str(tmp_path / "f_%d.png")))
    target = tmp_path / f"anim{suffix}"
    render_sequence(job(), times, parse_output(target), fps=2)
    assert not list(tmp_path.glob(".*.part"))
    with Image.open(target) as im:
        assert im.n_frames == 5 and im.size == (W, H)
        for k in range(5):
            im.seek(k)
            ours = np.asarray(im.convert("RGB"), dtype=int)
            frame = np.asarray(Image.open(tmp_path / f"f_{k}.png").convert("RGB"), dtype=int)
            if exact:
                assert (ours == frame).all()
            else:                                  # GIF: a 256-colour palette per frame
                assert np.abs(ours - frame).mean() < 4
            assert im.info.get("duration") == 500


def test_apng_and_webp_keep_alpha(tmp_path):
    for suffix in (".apng", ".webp"):
        target = tmp_path / f"a{suffix}"
        render_sequence(job(alpha=True), [4.0, 5.0], parse_output(target), fps=1)
        with Image.open(target) as im:
            alpha = np.asarray(im.convert("RGBA"))[..., 3]
        assert alpha.min() == 0 and alpha.max() == 255         # sky and sphere


@pytest.mark.parametrize("target, message", [("a.gif", r"\.gif has no alpha"),
                                             ("a.mp4", r"\.mp4 has no alpha")])
def test_alpha_needs_a_format_with_alpha(tmp_path, target, message):
    with pytest.raises(X3DError, match=message):
        render_sequence(job(alpha=True), [0.0], parse_output(tmp_path / target))


def test_resume_needs_frame_files(tmp_path):
    with pytest.raises(X3DError, match=r"--resume needs frame files"):
        render_sequence(job(), [0.0], parse_output(tmp_path / "a.gif"), resume=True)


def test_mp4_without_imageio_ffmpeg_says_how_to_install(tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "imageio_ffmpeg", None)        # import fails
    with pytest.raises(X3DError) as err:
        render_sequence(job(), [0.0], parse_output(tmp_path / "a.mp4"))
    assert str(err.value) == "writing .mp4 needs imageio-ffmpeg: pip install x3dtrace[video]"
    assert not (tmp_path / "a.mp4").exists()


def test_mp4_with_imageio_ffmpeg(tmp_path):
    imageio_ffmpeg = pytest.importorskip("imageio_ffmpeg")
    target = tmp_path / "a.mp4"
    render_sequence(SequenceJob(SPLINE, 25, 17, spp=1), frame_times(0, 4, 8),    # odd sides
                    parse_output(target), fps=4)
    frames, seconds = imageio_ffmpeg.count_frames_and_secs(str(target))
    assert frames == 8 and seconds == pytest.approx(2.0, abs=0.3)
    assert not list(tmp_path.glob(".*.part"))


def test_a_scene_error_in_a_frame_stops_the_sequence(tmp_path):
    # The sphere's radius is fine at load; a Sphere with radius ≤ 0 is an error when
    # it is rendered, and an IntegerSequencer switches it in at t ≥ 1.
    scene = tmp_path / "bad.x3d"
    scene.write_text(x3d("""
        <TimeSensor DEF="ts" cycleInterval="2" loop="true"/>
        <IntegerSequencer DEF="seq" key="0 0.5" keyValue="0 1"/>
        <Switch DEF="sw" whichChoice="0"><Shape><Box/></Shape>
        <Shape><Sphere radius="-1"/></Shape></Switch>
        <ROUTE fromNode="ts" fromField="fraction_changed" toNode="seq" toField="set_fraction"/>
        <ROUTE fromNode="seq" fromField="value_changed" toNode="sw" toField="whichChoice"/>"""))
    for jobs in (1, 2):
        with pytest.raises(X3DError, match=r"bad\.x3d:\d+: Sphere\.radius: must be > 0"):
            render_sequence(job(scene), frame_times(0, 2, 4),
                            FrameFiles(str(tmp_path / f"j{jobs}" / "f_%d.png")), jobs=jobs,
                            worker_start=0)
        assert not (tmp_path / f"j{jobs}" / "f_3.png").exists()
        assert not list((tmp_path / f"j{jobs}").glob(".*.part"))
    assert (tmp_path / "j1" / "f_1.png").exists()                 # frames before it are kept


def test_load_warnings_are_shown_once_whatever_the_jobs(tmp_path):
    scene = tmp_path / "warn.x3d"
    scene.write_text(x3d('\n<Shape><Box colour="1 0 0"/></Shape><TimeSensor loop="true"/>'))
    for jobs in (1, 2):
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            render_sequence(job(scene), frame_times(0, 4, 4),
                            FrameFiles(str(tmp_path / f"j{jobs}" / "f_%d.png")), jobs=jobs,
                            worker_start=0)
        messages = [str(w.message) for w in caught if issubclass(w.category, X3DWarning)]
        assert len(messages) == 1 and "warn.x3d:2: Box.colour: unknown field" in messages[0]


def test_render_warnings_travel_back_from_workers_and_show_once(tmp_path, monkeypatch):
    from x3dtrace.model import errors
    from x3dtrace.scene import Scene

    original = Scene.render_result

    def warning_render(self, *args, **kw):
        errors.warn("something approximated", errors.FileLoc("s.x3d", 7), "Sphere")
        return original(self, *args, **kw)

    monkeypatch.setattr(Scene, "render_result", warning_render)
    messages, _ = run_worker(monkeypatch, job(), [(3, 1.5, None)])   # what a worker sends
    frame = messages[1][1]
    assert frame.k == 3 and frame.image.shape == (H, W, 3) and frame.image.dtype == np.uint8
    assert frame.warnings == [(X3DWarning, "s.x3d:7: Sphere: something approximated")]
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("default")                          # as the CLI sets it
        render_sequence(job(), frame_times(0, 4, 4), FrameFiles(str(tmp_path / "%d.png")))
    messages = [str(w.message) for w in caught if issubclass(w.category, X3DWarning)]
    assert messages == ["s.x3d:7: Sphere: something approximated"]


def test_report_splits_the_time_of_a_frame(tmp_path):
    report = render_sequence(job(), frame_times(0, 2, 3), FrameFiles(str(tmp_path / "%d.png")))
    assert set(report.timings) == set(STAGES)
    per = report.per_frame()
    assert all(per[s] >= 0 for s in STAGES) and per["total"] > 0
    assert per["evaluate"] + per["flatten"] + per["build"] <= per["total"]
    assert report.wall > 0


# -- per-frame work: only what changes ------------------------------------------------------
@pytest.mark.parametrize("path", [pytest.param(SPLINE, id="spline"),
                                  pytest.param(course("animacoes/danca/danca.x3d"), id="danca",
                                               marks=requires_shared)])
def test_the_moving_sphere_is_tessellated_once(tmp_path, monkeypatch, path):
    calls = []
    original = tessellate.tessellate

    def counting(node, values, segments):
        calls.append((node.type_name, segments))
        return original(node, values, segments)

    monkeypatch.setattr(tessellate, "tessellate", counting)
    scene = x3dtrace.load(path)
    times = frame_times(0, 3, 24)                                  # the whole 8 s cycle
    render_sequence(SequenceJob(path, 160, 120, spp=1), times,
                    FrameFiles(str(tmp_path / "f_%02d.png")), scene=scene)
    assert len(calls) == 1 and calls[0][0] == "Sphere", calls
    positions = {tuple(x3dtrace.animation.values.evaluate(scene.graph, t).get(
        scene.graph.node("esfera"), "translation")) for t in times}
    assert len(positions) == 24                                    # it did move


def test_animated_coordinates_are_retessellated_only_when_they_change(monkeypatch):
    calls = []
    original = tessellate.tessellate
    monkeypatch.setattr(tessellate, "tessellate",
                        lambda n, v, s: calls.append(n.type_name) or original(n, v, s))
    scene = x3dtrace.loads(x3d("""
        <TimeSensor DEF="ts" cycleInterval="2"/>
        <CoordinateInterpolator DEF="coi" key="0 1"
            keyValue="0 0 0 1 0 0 0 1 0  0 0 0 2 0 0 0 2 0"/>
        <Shape><IndexedFaceSet coordIndex="0 1 2"><Coordinate DEF="co" point="0 0 0 1 0 0 0 1 0"/>
        </IndexedFaceSet></Shape><Shape><Box/></Shape>
        <ROUTE fromNode="ts" fromField="fraction_changed" toNode="coi" toField="set_fraction"/>
        <ROUTE fromNode="coi" fromField="value_changed" toNode="co" toField="point"/>"""))
    for t in (0.0, 0.5, 1.0, 0.5):
        scene.render(8, 6, time=t)
    assert calls.count("Box") == 1
    assert calls.count("IndexedFaceSet") == 4          # a new value each frame, even a repeat


def test_workers_leave_no_processes_behind(tmp_path):
    report = render_sequence(job(), frame_times(0, 2, 4), FrameFiles(str(tmp_path / "%d.png")),
                             jobs=3, worker_start=0)
    assert report.workers == 2
    assert not [p for p in multiprocessing.active_children() if p.is_alive()
                and p.name.startswith("x3dtrace-worker")]
    assert os.path.exists(tmp_path / "3.png")


def test_progress_without_tqdm_is_a_counter_with_eta(monkeypatch, capsys):
    from x3dtrace.output.sequence import _Progress

    monkeypatch.setitem(sys.modules, "tqdm", None)
    bar = _Progress(2, enabled=True)
    bar.update()
    bar.update()
    bar.close()
    err = capsys.readouterr().err
    assert "frame 1/2" in err and "frame 2/2" in err and "ETA" in err
    bar = _Progress(2, enabled=True)
    bar.update()
    bar.write("a note", lambda line: print(line, file=sys.stderr))
    err = capsys.readouterr().err
    assert err.endswith(" \na note\n")                       # on a line of its own
    off = _Progress(2, enabled=False)
    off.update()
    off.close()
    assert capsys.readouterr().err == ""
