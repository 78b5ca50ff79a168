"""MovieTexture: the frame shown at each scene time, from the TimeSensor rules with
cycleInterval = duration / |speed| (ISO/IEC 19775-1 16.4.3, 8.2)."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

import x3dtrace
from tests.conftest import x3d

imageio_ffmpeg = pytest.importorskip(
    "imageio_ffmpeg", reason="MovieTexture needs the video extra (imageio-ffmpeg)")

#: Frame k of the test movie (1 frame per second): a flat colour.
COLOURS = ([1, 0, 0], [0, 1, 0], [0, 0, 1], [1, 1, 1])


@pytest.fixture(scope="module")
def movie(tmp_path_factory):
    path = tmp_path_factory.mktemp("movie") / "four.mov"
    writer = imageio_ffmpeg.write_frames(str(path), (8, 8), fps=1, codec="png",
                                         pix_fmt_in="rgb24", pix_fmt_out="rgb24",
                                         macro_block_size=1)
    writer.send(None)
    for colour in COLOURS:
        writer.send(np.full((8, 8, 3), np.array(colour) * 255, np.uint8))
    writer.close()
    return path


def render(movie, attrs, t, size=9):
    text = x3d('<Viewpoint position="0 0 3"/><NavigationInfo headlight="false"/>'
               f'<Shape><Appearance><MovieTexture url=\'"{movie.name}"\' {attrs}/></Appearance>'
               '<Box/></Shape>')
    return x3dtrace.loads(text, base_dir=movie.parent).render(size, size, time=t)


def centre(movie, attrs, t):
    return render(movie, attrs, t)[4, 4]


@pytest.mark.parametrize("t, frame", [(0.0, 0), (0.5, 0), (1.0, 1), (2.5, 2), (3.9, 3),
                                      (4.5, 0), (9.2, 1)])
def test_looping_movie_shows_the_frame_of_its_time(movie, t, frame):
    assert_allclose(centre(movie, 'loop="true"', t), COLOURS[frame], atol=1e-6)


@pytest.mark.parametrize("attrs, t, frame", [
    ('loop="false"', 10.0, 3),                       # ended: the last frame stays
    ('loop="true" startTime="5"', 2.0, 0),           # not started: the first frame
    ('loop="true" startTime="5"', 6.5, 1),
    ('loop="true" speed="2"', 1.6, 3),               # twice as fast: position 3.2 s
    ('loop="true" speed="-1"', 0.5, 3),              # backwards from the end
    ('loop="true" speed="0"', 2.5, 0)])
def test_start_end_and_speed(movie, attrs, t, frame):
    assert_allclose(centre(movie, attrs, t), COLOURS[frame], atol=1e-6)


def test_unreadable_movie_warns_and_shows_the_checker(tmp_path):
    (tmp_path / "bad.mp4").write_bytes(b"not a movie at all")
    with pytest.warns(x3dtrace.X3DWarning, match=r"MovieTexture\.url: cannot read movie bad\.mp4"):
        image = render(tmp_path / "bad.mp4", "", 0.0, size=33)
    magenta = np.all(np.abs(image - [1, 0, 1]) < 1e-6, axis=-1)
    assert magenta.sum() > 50                          # the missing-texture checker
