"""``x3dtrace animate``: the command line, parallel jobs and resuming a killed run.

Most tests start the real command in a subprocess (it is what users run, and
killing it part-way is the point of acceptance 5).  Images are tiny.
"""

import os
import signal
import subprocess
import sys
import time

import pytest
from PIL import Image

from tests.conftest import ROOT

SPLINE = ROOT / "scenes" / "spline.x3d"
EXE = [sys.executable, "-m", "x3dtrace.cli"]
SMALL = ["--size", "24x18", "--spp", "1"]
#: Workers start whatever the sequence's length (these are too short to gain from them).
WORKERS = {**os.environ, "X3DTRACE_WORKER_START": "0"}


def animate(*args, cwd=None, check=True, **kw):
    proc = subprocess.run(EXE + ["animate", *map(str, args)], capture_output=True, text=True,
                          cwd=cwd, timeout=120, **kw)
    if check:
        assert proc.returncode == 0, proc.stderr
    return proc


def frames(folder):
    return {p.name: p.read_bytes() for p in sorted(folder.glob("*.png"))}


def test_frames_named_from_zero_with_a_summary_line(tmp_path, run):
    rc, out, err = run("animate", SPLINE, *SMALL, "--fps", 4, "--start", 1, "--duration", 1,
                       "-o", tmp_path / "frames" / "frame_%04d.png")
    assert rc == 0
    assert sorted(frames(tmp_path / "frames")) == [f"frame_{k:04d}.png" for k in range(4)]
    assert "4 frames, 24x18, spp 1, t = 1 … 1.75 s at 4 fps" in out
    assert err == ""                               # not a TTY: no progress bar
    with Image.open(tmp_path / "frames" / "frame_0000.png") as im:
        assert im.size == (24, 18) and im.mode == "RGB"


def test_default_duration_is_one_cycle_of_the_longest_sensor(tmp_path, run):
    assert run("animate", SPLINE, *SMALL, "--fps", 2, "-q", "-o", tmp_path / "%02d.png")[0] == 0
    assert len(frames(tmp_path)) == 16             # cycleInterval 8 s at 2 fps


def test_frame_k_is_the_still_at_start_plus_k_over_fps(tmp_path, run):
    # Same default spp (4) as render: a frame is byte for byte the still.
    run("animate", SPLINE, "--size", "30x20", "--fps", 3, "--start", 0.5, "--frames", 3, "-q",
        "-o", tmp_path / "f_%d.png")
    run("render", SPLINE, "--size", "30x20", "--time", repr(0.5 + 2 / 3),
        "-o", tmp_path / "still.png")
    assert (tmp_path / "f_2.png").read_bytes() == (tmp_path / "still.png").read_bytes()


def test_quiet_prints_nothing_and_timings_split_the_frame(tmp_path, run):
    assert run("animate", SPLINE, *SMALL, "--frames", 2, "-q", "-o", tmp_path / "%d.png") == \
        (0, "", "")
    rc, out, _ = run("animate", SPLINE, *SMALL, "--frames", 2, "--timings",
                     "-o", tmp_path / "%d.png")
    line = out.splitlines()[-1]
    assert line.startswith("ms per frame: evaluate ")
    for stage in ("flatten", "build", "rays", "cast", "shade", "total"):
        assert f" {stage} " in line
    rc, out, _ = run("animate", SPLINE, *SMALL, "--frames", 3, "--resume",
                     "-o", tmp_path / "%d.png")
    assert "3 frames (2 already there)" in out


@pytest.mark.parametrize("suffix", [".gif", ".apng", ".webp"])
def test_animation_files(tmp_path, run, suffix):
    target = tmp_path / f"anim{suffix}"
    assert run("animate", SPLINE, *SMALL, "--fps", 2, "--frames", 3, "-q", "-o", target)[0] == 0
    with Image.open(target) as im:
        assert im.n_frames == 3 and im.size == (24, 18)


def test_mp4_without_the_video_extra_is_a_one_line_error(tmp_path, monkeypatch, run):
    monkeypatch.setitem(sys.modules, "imageio_ffmpeg", None)
    rc, _, err = run("animate", SPLINE, "--size", "8x8", "--frames", "2",
                     "-o", tmp_path / "a.mp4")
    assert rc == 2
    assert err == "error: writing .mp4 needs imageio-ffmpeg: pip install x3dtrace[video]\n"
    assert not (tmp_path / "a.mp4").exists()


@pytest.mark.parametrize("args, message", [
    (["-o", "out.png"], "numbered pattern"),
    (["-o", "out.avi"], ".gif, .apng, .webp or .mp4"),
    (["-o", "a.gif", "--resume"], "--resume needs frame files"),
    (["-o", "a.gif", "--alpha"], ".gif has no alpha channel"),
])
def test_bad_options_are_one_line_errors(tmp_path, monkeypatch, run, args, message):
    monkeypatch.chdir(tmp_path)
    rc, _, err = run("animate", SPLINE, *SMALL, "--frames", 1, *args)
    assert rc == 2
    assert err.count("\n") == 1 and err.startswith("error: ") and message in err
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("args", [["--fps", "0"], ["--duration", "-1"], ["--jobs", "0"],
                                  ["--duration", "1", "--frames", "3"]])
def test_bad_numbers_are_usage_errors(tmp_path, run, args):
    rc, _, err = run("animate", SPLINE, *args, "-o", tmp_path / "%d.png")
    assert rc == 2 and "animate: error:" in err


def test_a_bad_scene_names_file_and_line(tmp_path, run):
    scene = tmp_path / "bad.x3d"
    scene.write_text('<X3D><Scene>\n<TimeSensor cycleInterval="-1"/></Scene></X3D>')
    rc, _, err = run("animate", scene, "-o", tmp_path / "%d.png")
    assert rc == 2
    assert err == (f"error: {scene}:2: TimeSensor.cycleInterval: must be a finite time > 0 "
                   "seconds, not -1.0\n")


def test_progress_bar_on_a_terminal_only(tmp_path):
    pytest.importorskip("tqdm")
    import fcntl
    import pty
    import struct
    import termios
    import threading

    master, slave = pty.openpty()
    fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack("HHHH", 24, 100, 0, 0))  # 100 columns
    shown = bytearray()

    def read():
        while True:
            try:
                chunk = os.read(master, 4096)
            except OSError:                       # EIO: the terminal's last writer left
                return
            if not chunk:
                return
            shown.extend(chunk)

    reader = threading.Thread(target=read, daemon=True)
    reader.start()
    try:
        proc = subprocess.run(EXE + ["animate", str(SPLINE), *SMALL, "--frames", "3", "-o",
                                     str(tmp_path / "%d.png")],
                              stdout=subprocess.PIPE, stderr=slave, timeout=60)
    finally:
        os.close(slave)
        reader.join(timeout=10)
        os.close(master)
    assert proc.returncode == 0
    assert b"/3" in shown and b"frame/s" in shown, bytes(shown)
    assert b"3 frames" in proc.stdout                        # the summary stays on stdout
    quiet = animate(SPLINE, *SMALL, "--frames", 3, "-q", "-o", tmp_path / "%d.png")
    assert quiet.stderr == "" and quiet.stdout == ""


# -- acceptance 5: jobs and resume give the serial run's bytes ------------------------------
def _start_and_kill(args, folder, sig, at_least):
    """Start ``animate`` in its own session (workers forced); kill it with ``sig`` once
    ``at_least`` frames exist.  Returns how many frames existed at the kill (the run was
    still going)."""
    proc = subprocess.Popen(EXE + ["animate", *map(str, args)], stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE, start_new_session=True, env=WORKERS)
    deadline = time.monotonic() + 60
    try:
        while len(list(folder.glob("*.png"))) < at_least:
            assert proc.poll() is None, proc.stderr.read().decode()
            assert time.monotonic() < deadline
            time.sleep(0.005)
        assert proc.poll() is None, "the run ended before it could be killed"
        done = len(list(folder.glob("*.png")))
        os.kill(proc.pid, sig)
        proc.wait(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
        proc.stderr.close()
    # No process of the run may survive it (workers watch their parent).
    for _ in range(100):
        try:
            os.killpg(proc.pid, 0)
        except ProcessLookupError:
            break
        time.sleep(0.05)
    else:
        pytest.fail("processes of the killed run are still alive")
    return done


N_FRAMES = 20
#: About 60 ms a frame, so that a run can be caught part-way.
HEAVY = ["--size", "64x48", "--spp", "16", "--fps", "6", "--frames", str(N_FRAMES), "-q"]


@pytest.fixture(scope="module")
def reference_frames(tmp_path_factory):
    """The serial, uninterrupted run."""
    folder = tmp_path_factory.mktemp("reference")
    animate(SPLINE, *HEAVY, "-o", folder / "f_%03d.png")
    return frames(folder)


def test_jobs_2_is_byte_identical_to_serial(tmp_path, reference_frames):
    animate(SPLINE, *HEAVY, "--jobs", "2", "-o", tmp_path / "f_%03d.png", env=WORKERS)
    assert len(reference_frames) == N_FRAMES and frames(tmp_path) == reference_frames


def test_jobs_on_a_short_sequence_render_serially_and_say_so(tmp_path, run, monkeypatch):
    monkeypatch.delenv("X3DTRACE_WORKER_START", raising=False)
    rc, out, err = run("animate", SPLINE, *SMALL, "--frames", 3, "--jobs", 2, "-o",
                       tmp_path / "j" / "%d.png")
    assert rc == 0 and "3 frames, 24x18" in out
    lines = err.splitlines()
    assert len(lines) == 1
    assert lines[0].startswith("--jobs 2: 3 frames are too few to gain from workers (")
    assert lines[0].endswith("; rendering serially")
    rc, out, err = run("animate", SPLINE, *SMALL, "--frames", 3, "--jobs", 2, "-q", "-o",
                       tmp_path / "q" / "%d.png")
    assert rc == 0 and out == "" and err == ""
    rc, _, _ = run("animate", SPLINE, *SMALL, "--frames", 3, "-o", tmp_path / "s" / "%d.png")
    assert rc == 0 and frames(tmp_path / "j") == frames(tmp_path / "s") == frames(tmp_path / "q")


@pytest.mark.parametrize("sig, jobs, resume_jobs", [
    (signal.SIGKILL, 1, 1), (signal.SIGKILL, 2, 1), (signal.SIGTERM, 2, 2)],
    ids=["kill-serial", "kill-jobs2", "term-jobs2"])
def test_killed_then_resumed_is_byte_identical(tmp_path, reference_frames, sig, jobs,
                                               resume_jobs):
    folder = tmp_path / "frames"
    args = [SPLINE, *HEAVY, "-o", folder / "f_%03d.png"]
    done = _start_and_kill([*args, "--jobs", jobs], folder, sig, at_least=4)
    assert 4 <= done < N_FRAMES
    partial = frames(folder)
    assert all(reference_frames[name] == data for name, data in partial.items())
    animate(*args, "--jobs", resume_jobs, "--resume", env=WORKERS)
    assert frames(folder) == reference_frames
    assert not list(folder.glob(".*.part"))
