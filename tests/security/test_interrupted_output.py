"""An interrupted render leaves no partial image; an existing file is replaced only whole.

Through the real command line (``.venv/bin/x3dtrace render`` in a subprocess):
the output file exists beforehand with known bytes; the render is signalled
while it is casting rays (a sitecustomize hook reports the first tile on
stderr); afterwards the old bytes must be intact and no temporary
``.NAME.*.part`` file may remain.
output.py writes a temporary file in the target folder and os.replace()s it.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from tests.conftest import ROOT, SCENES
from x3dtrace.output import image as output

X3DTRACE = Path(sys.executable).with_name("x3dtrace")
if not X3DTRACE.exists():                              # not run from the project's venv
    X3DTRACE = ROOT / ".venv" / "bin" / "x3dtrace"
CUBE = SCENES / "cube.x3d"
#: About 2–3 s of casting on 2 cores: long enough to be caught in the middle.
BIG = ["--size", "1500x1500", "--spp", "4"]


def existing_output(folder: Path) -> tuple[Path, bytes]:
    path = folder / "out.png"
    Image.fromarray(np.full((3, 5, 3), 77, np.uint8)).save(path)
    return path, path.read_bytes()


def leftovers(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir() if p.name.endswith(".part"))


#: A sitecustomize module put on the subprocess's PYTHONPATH: it changes nothing but
#: writes a marker to stderr when the first tile starts, so the test knows the command
#: is casting rays (thread counts or CPU time would depend on the machine).
HOOK = """
import sys
try:
    import x3dtrace.render as _render
except Exception:
    pass
else:
    _tile, _seen = _render._render_tile, []

    def _marked(*args, **kwargs):
        if not _seen:
            _seen.append(True)
            sys.stderr.write("TILE-STARTED\\n")
            sys.stderr.flush()
        return _tile(*args, **kwargs)

    _render._render_tile = _marked
"""


def start_render(out: Path, *args) -> subprocess.Popen:
    hook = out.parent / "hook"
    hook.mkdir(exist_ok=True)
    (hook / "sitecustomize.py").write_text(HOOK)
    env = dict(os.environ, PYTHONPATH=str(hook))
    return subprocess.Popen([str(X3DTRACE), "render", str(CUBE), "-o", str(out), *args],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=ROOT,
                            env=env)


def wait_until_rendering(proc: subprocess.Popen) -> None:
    """Return once the first tile is being cast (the hook's marker), plus a moment."""
    for line in proc.stderr:
        if line.strip() == "TILE-STARTED":
            time.sleep(0.2)
            return
    proc.wait()
    pytest.fail(f"the render ended before it could be interrupted: {proc.returncode}")


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_interrupted_render_leaves_the_old_file_and_no_partial_one(tmp_path, sig):
    out, before = existing_output(tmp_path)
    proc = start_render(out, *BIG)
    wait_until_rendering(proc)
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    assert "interrupted" in err
    assert out.read_bytes() == before
    assert leftovers(tmp_path) == []


def test_killed_render_leaves_the_old_file(tmp_path):
    """SIGKILL cannot be caught: the old file survives because nothing is written to it."""
    out, before = existing_output(tmp_path)
    proc = start_render(out, *BIG)
    wait_until_rendering(proc)
    proc.kill()
    proc.communicate(timeout=60)
    assert out.read_bytes() == before


def test_interrupt_stops_the_render_promptly(tmp_path):
    out, before = existing_output(tmp_path)
    proc = start_render(out, "--size", "6000x6000", "--spp", "4")    # ~40 s of work
    wait_until_rendering(proc)
    t = time.monotonic()
    proc.send_signal(signal.SIGINT)
    try:
        proc.communicate(timeout=5)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.communicate()
    assert out.read_bytes() == before
    assert time.monotonic() - t < 5, "still rendering 5 s after SIGINT"


def test_complete_render_replaces_the_file_by_rename(tmp_path):
    out, before = existing_output(tmp_path)
    inode = out.stat().st_ino
    done = subprocess.run([str(X3DTRACE), "render", str(CUBE), "-o", str(out), "--size",
                           "31x21", "--spp", "1"], capture_output=True, text=True, timeout=120,
                          cwd=ROOT)
    assert done.returncode == 0, done.stderr
    assert out.stat().st_ino != inode                 # a new file renamed over the old one
    with Image.open(out) as im:
        assert im.size == (31, 21)
        assert tuple(im.convert("RGB").getpixel((15, 10))) == (168, 168, 15)  # the seed cube
    assert leftovers(tmp_path) == []


def test_failed_write_keeps_the_old_file_and_removes_the_temporary(tmp_path):
    out, before = existing_output(tmp_path)

    def half_then_fail(tmp):
        Path(tmp).write_bytes(b"\x89PNG half")
        raise OSError("disk full")

    with pytest.raises(OSError, match="disk full"):
        output.atomic_write(out, half_then_fail)
    assert out.read_bytes() == before
    assert leftovers(tmp_path) == []


def test_interrupt_during_the_write_keeps_the_old_file(tmp_path, monkeypatch):
    out, before = existing_output(tmp_path)

    def interrupted(tmp):
        Path(tmp).write_bytes(b"\x89PNG half")
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        output.atomic_write(out, interrupted)
    assert out.read_bytes() == before
    assert leftovers(tmp_path) == []
