"""Frame counts and frame durations at the edges (issue 17): refused before any work.

References: the limit is MAX_FRAMES whatever option spells the count; a GIF stores a
frame's delay in 16 bits of 1/100 s (GIF89a, Graphic Control Extension), so at most
655.35 s a frame.
"""

import signal

import pytest

from x3dtrace import cli
from x3dtrace.model.errors import X3DError
from x3dtrace.output.sequence import MAX_FRAMES, check_output, frame_times, parse_output

SPLINE = "scenes/spline.x3d"


def test_a_frame_count_over_the_limit_is_refused_however_it_is_given():
    with pytest.raises(X3DError, match="more than the limit"):
        frame_times(0.0, 24.0, MAX_FRAMES + 1)
    assert len(frame_times(0.0, 24.0, 3)) == 3


@pytest.mark.parametrize("fps", [0.0, -1.0, float("inf"), float("nan")])
def test_frame_times_refuse_a_bad_fps(fps):
    with pytest.raises(X3DError, match="fps must be"):
        frame_times(0.0, fps, 2)


def test_a_gif_frame_longer_than_its_16_bit_delay_is_refused():
    gif = parse_output("a.gif")
    assert check_output(gif, fps=1 / 655.35) is None            # exactly the longest
    with pytest.raises(X3DError, match="longer than the 655.35 s"):
        check_output(gif, fps=1 / 700)


@pytest.mark.parametrize("args", [
    ["--frames", str(10 * MAX_FRAMES), "-o", "f_%d.png"],
    ["--fps", "0.0001", "--frames", "2", "-o", "low.gif"],
])
def test_the_cli_refuses_them_in_one_line(tmp_path, capsys, monkeypatch, args):
    monkeypatch.setattr(signal, "signal", lambda *a: None)
    monkeypatch.chdir(tmp_path)
    from tests.conftest import ROOT

    status = cli.main(["animate", str(ROOT / SPLINE), "--size", "8x6", *args])
    err = capsys.readouterr().err
    assert status == 2 and err.count("\n") == 1 and err.startswith("error: ")
    assert not list(tmp_path.iterdir())
