"""MovieTexture frames (ISO/IEC 19775-1 16.4.3) read with imageio-ffmpeg.

A movie plays on the scene clock like a TimeSensor whose cycleInterval is the
movie's duration divided by |speed| (:mod:`x3dtrace.animation.timesensor`: startTime,
stopTime, pause/resume, loop).  The frame shown at time t is the one whose
display interval contains the movie position; before the movie starts it is
the first frame, after a non-looping movie ends the last one; speed < 0 plays
backwards, speed 0 holds the first frame.  So every frame of an animation is
computed from its time alone.

The movie is untrusted input too: only local files (the texture URL rules),
frames of at most MAX_TEXTURE_SIDE per side and MAX_TEXELS texels, and at most
:data:`MAX_MOVIE_TEXELS` texels in all frames together, each checked from the
file's header before a frame is decoded (pillow reads the header of a GIF, APNG or
WebP, whose canvas ffmpeg would allocate however small the file; an ffmpeg run that
decodes nothing reads any other container's), read by ffmpeg with the ``file``
protocol only and the container formats of :data:`FORMATS` (no playlists or
concat lists that could name other files or the network), one frame decoded
per lookup.  Reading needs
the ``video`` extra (imageio-ffmpeg); without it MovieTexture warns and the
shape is drawn untextured.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np

from x3dtrace.animation.timesensor import timesensor_state
from x3dtrace.model.errors import X3DError
from x3dtrace.textures.image import MAX_TEXELS, MAX_TEXTURE_SIDE, check_image_size

#: Most texels a movie may declare in all its frames together (width × height ×
#: frames): 2³² = 4,294,967,296, e.g. 2,000 frames of 1920×1080.  Each frame on its own
#: is held to the texture limits (MAX_TEXTURE_SIDE, MAX_TEXELS).
MAX_MOVIE_TEXELS = 1 << 32

#: ffmpeg demuxers a movie may use (ffmpeg's -format_whitelist).
FORMATS = "mov,mp4,m4a,3gp,3g2,mj2,matroska,webm,avi,mpeg,mpegts,mpegvideo,gif,ogg,flv"
_INPUT = ["-protocol_whitelist", "file", "-format_whitelist", FORMATS]


@dataclasses.dataclass(frozen=True)
class MovieInfo:
    fps: float
    duration: float
    size: tuple[int, int]

    @property
    def frames(self) -> int:
        return max(1, int(round(self.duration * self.fps)))


def available() -> bool:
    try:
        import imageio_ffmpeg  # noqa: F401
    except ImportError:
        return False
    return True


def info(path: Path, loc=None, label=None) -> MovieInfo:
    """Frame rate, duration and size of a movie file; X3DError if unreadable or over
    the size limits.  Nothing is decoded: the sizes come from the headers."""
    _check_image_header(path, loc, label)
    meta, _ = _open(path, 0.0, loc, label)
    w, h = (int(v) for v in meta["size"])
    if w > MAX_TEXTURE_SIDE or h > MAX_TEXTURE_SIDE or w * h > MAX_TEXELS:
        raise X3DError(f"movie {path.name} is {w}x{h}, over the limit of {MAX_TEXTURE_SIDE} "
                       "per side", loc, label, "url")
    fps = float(meta.get("fps") or 0.0)
    duration = float(meta.get("duration") or 0.0)
    if not (fps > 0 and math.isfinite(fps) and duration > 0 and math.isfinite(duration)):
        raise X3DError(f"movie {path.name} has no frame rate or duration ffmpeg can read",
                       loc, label, "url")
    frames = duration * fps
    if not frames * w * h <= MAX_MOVIE_TEXELS:      # also catches an overflow to inf
        raise X3DError(f"movie {path.name} declares {w}x{h} × {frames:.4g} frames, over the "
                       f"limit of {MAX_MOVIE_TEXELS} texels in all", loc, label, "url")
    return MovieInfo(fps, duration, (w, h))


def _check_image_header(path: Path, loc, label) -> None:
    """Size-check a movie pillow can read the header of (GIF, APNG, WebP): canvas and
    frame count, before ffmpeg sees it (ffmpeg allocates the declared canvas)."""
    import warnings

    from PIL import Image, UnidentifiedImageError

    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", Image.DecompressionBombWarning)
            im = Image.open(path)               # identifies the format from the header
        with im:
            known = im.format in ("GIF", "PNG", "WEBP")
    except UnidentifiedImageError:
        return                                  # a container pillow does not read
    except Image.DecompressionBombError:
        known = True                            # check_image_size says it
    except Exception:                           # noqa: BLE001 - ffmpeg's verdict decides
        return
    if known:
        check_image_size(path, MAX_MOVIE_TEXELS, "movie", loc, label, "url", frames=True)


def frame_index(movie: MovieInfo, time: float, *, loop: bool, speed: float,
                start_time: float, stop_time: float, pause_time: float,
                resume_time: float) -> int:
    """The frame shown at scene time ``time`` (0 … movie.frames − 1)."""
    if speed == 0 or not math.isfinite(speed):
        return 0
    state = timesensor_state(time, cycle_interval=movie.duration / abs(speed), loop=loop,
                             start_time=start_time, stop_time=stop_time,
                             pause_time=pause_time, resume_time=resume_time)
    if not state.emitted:
        return 0                                   # not started yet: the first frame
    fraction = state.fraction if speed > 0 else 1.0 - state.fraction
    return min(int(math.floor(fraction * movie.frames)), movie.frames - 1)


def read_frame(path: Path, movie: MovieInfo, index: int, loc=None, label=None) -> np.ndarray:
    """Frame ``index`` as (h, w, 3) float64 in [0, 1], row 0 at the bottom."""
    # ffmpeg gives the first frame whose time is ≥ the seek point: seek a quarter
    # frame before the frame's start so rounding cannot skip to the next one.
    seek = max(0.0, (index - 0.25) / movie.fps)
    meta, data = _open(path, seek, loc, label, frame=True)
    w, h = meta["size"]
    if data is None or len(data) != w * h * 3:
        raise X3DError(f"movie {path.name}: no frame {index}", loc, label, "url")
    image = np.frombuffer(data, np.uint8).reshape(h, w, 3)[::-1] / 255.0
    return np.ascontiguousarray(image)


#: Longest one ffmpeg call may take (a hostile file must not hang a render).
TIMEOUT_S = 30.0


def _open(path: Path, seek: float, loc, label, frame: bool = False):
    """Run ffmpeg for one frame at ``seek`` seconds: (header metadata, RGB bytes); with
    ``frame`` False ffmpeg only reads the headers (no output, nothing decoded)."""
    import subprocess

    import imageio_ffmpeg
    from imageio_ffmpeg._parsing import parse_ffmpeg_header  # what read_frames uses

    command = [imageio_ffmpeg.get_ffmpeg_exe(), "-hide_banner", "-nostdin", *_INPUT,
               "-ss", f"{seek:.6f}", "-i", str(path)]
    if frame:
        command += ["-frames:v", "1", "-f", "rawvideo", "-pix_fmt", "rgb24", "-"]
    try:
        done = subprocess.run(command, capture_output=True, timeout=TIMEOUT_S, check=False)
    except (OSError, subprocess.TimeoutExpired) as exc:
        raise X3DError(f"cannot read movie {path.name}: {exc}", loc, label, "url") from None
    text = done.stderr.decode("utf-8", "replace")
    try:
        meta = parse_ffmpeg_header(text)
    except (ValueError, IndexError, KeyError, TypeError, AttributeError):
        lines = [ln for ln in text.strip().splitlines() if ln.strip()]
        reason = lines[-1] if lines else f"ffmpeg exit status {done.returncode}"
        raise X3DError(f"cannot read movie {path.name}: {reason[:200]}", loc, label,
                       "url") from None
    return meta, (done.stdout if frame else None)
