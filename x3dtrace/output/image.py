"""Image output: 8-bit quantisation and the one encoder of each image format.

8-bit value = round(clamp(I, 0, 1)·255) (X3D-NOTES, project decisions).  A
file is written to a temporary name in the target folder and renamed over
the target only when complete, so an interrupted write never leaves a
partial image and an existing file is replaced only by a whole one.

Encoders
--------
An image is an (h, w, 3) RGB or (h, w, 4) RGBA uint8 array (:func:`to_8bit_image`
makes one from linear colour and alpha).  :func:`encode` turns it into the bytes
of a file of one format and :func:`write_image` writes those atomically; both
look the format up by file suffix in :data:`ENCODERS`.  Stills (:func:`save_png`),
sequence frame files, the passes' pictures, the comparison's heat map and the
cluster's frames all come through here, so each format is written one way.
Animated files (.gif, .apng, .webp) are :func:`encode_animation` /
:func:`write_animation`, from the same frame conversion; :data:`ANIMATIONS`
says what each container holds.
"""

from __future__ import annotations

import dataclasses
import io
import os
import stat
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import BinaryIO

import numpy as np
from PIL import Image

from x3dtrace.model.errors import X3DError

#: Rows converted at a time by :func:`to_8bit` (bounds its float64 temporaries).
_BLOCK_ROWS = 256


def to_8bit(image: np.ndarray) -> np.ndarray:
    """(h, w, c) float linear values → (h, w, c) uint8, round(clamp·255); NaN → 0.

    Converted in blocks of rows, so a 4096² image needs a few MB of float64
    temporaries rather than a full-size copy.
    """
    image = np.asarray(image)
    out = np.empty(image.shape, np.uint8)
    rows = image.shape[0] if image.ndim else 1
    for r0 in range(0, max(rows, 1), _BLOCK_ROWS):
        block = np.array(image[r0:r0 + _BLOCK_ROWS], dtype=np.float64)
        np.nan_to_num(block, copy=False, nan=0.0, posinf=1.0, neginf=0.0)
        np.clip(block, 0.0, 1.0, out=block)
        block *= 255.0
        np.rint(block, out=block)
        out[r0:r0 + _BLOCK_ROWS] = block
    return out


def _read_umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


#: The process's umask, read once at import (reading it means setting it, which is
#: not safe while other threads create files).
_UMASK = _read_umask()


def _kind(mode: int) -> str | None:
    """What a file of ``mode`` is when it is not a regular file (None: it is one)."""
    if stat.S_ISREG(mode):
        return None
    for test, name in ((stat.S_ISDIR, "a folder"), (stat.S_ISFIFO, "a named pipe (FIFO)"),
                       (stat.S_ISCHR, "a character device"), (stat.S_ISBLK, "a block device"),
                       (stat.S_ISSOCK, "a socket")):
        if test(mode):
            return name
    return "not a regular file"


def _name_max(folder: Path) -> int:
    try:
        return os.pathconf(folder if folder.is_dir() else ".", "PC_NAME_MAX")
    except (OSError, ValueError):
        return 255


def check_output_path(path, protected=()) -> Path:
    """Refuse an output ``path`` that writing would wrongly replace; returns it as a Path.

    Only a regular file, or a name that does not exist yet, is ever replaced: a folder,
    a named pipe, a device (``/dev/null`` included: x3dtrace would replace the device
    with a file; write to a file and delete it instead), a socket, or a symbolic link to
    any of those is an :class:`X3DError`, and so is a name too long for its folder and
    any of the ``protected`` files (pass ``scene.files()``: the scene file and every
    file it reads, so ``-o`` cannot overwrite the input).  A symbolic link to a regular
    file is replaced by the new file (its target is left alone).  The message names
    ``path`` as given, never a temporary name.
    """
    given = os.fspath(path)
    path = Path(path)
    name_max = _name_max(path.parent)
    if len(os.fsencode(path.name)) > name_max:
        raise X3DError(f"cannot write {given}: the file name is "
                       f"{len(os.fsencode(path.name))} bytes, over the {name_max} its folder "
                       "allows")
    try:
        info = os.lstat(path)
        if stat.S_ISLNK(info.st_mode):
            try:
                target = os.stat(path)
            except FileNotFoundError:
                target = None                     # a dangling link: replaced, as a new name
            kind = None if target is None else _kind(target.st_mode)
            if kind:
                raise X3DError(f"cannot write {given}: it is a symbolic link to {kind}; "
                               "x3dtrace replaces only regular files")
        else:
            kind = _kind(info.st_mode)
            if kind:
                raise X3DError(f"cannot write {given}: it is {kind}; x3dtrace replaces only "
                               "regular files")
    except FileNotFoundError:
        info = None
    except OSError as exc:                        # ENAMETOOLONG, ENOTDIR, ELOOP, EACCES
        raise X3DError(f"cannot write {given}: {exc.strerror or exc}") from None
    if protected:
        _check_protected(path, given, info, protected)
    return path


def _check_protected(path: Path, given: str, info, protected) -> None:
    try:
        places = {Path(os.path.realpath(path.parent)) / path.name, Path(os.path.realpath(path))}
    except (OSError, ValueError):
        places = {path.absolute()}
    for item in protected:
        other = Path(item)
        try:
            same = Path(os.path.realpath(other)) in places or (
                info is not None and os.path.samefile(path, other))
        except (OSError, ValueError):
            same = False
        if same:
            raise X3DError(f"cannot write {given}: it is {other}, a file the scene reads "
                           "(x3dtrace never overwrites its input)")


def atomic_write(path, write) -> None:
    """Call ``write(tmp_path)`` then rename the temporary file onto ``path``.

    The file gets the usual permissions (0666 less the umask), not mkstemp's 0600.
    ``path`` is checked first (:func:`check_output_path`): only a regular file or a new
    name is replaced, and every error names ``path`` as given, not the temporary name.
    """
    given = os.fspath(path)
    path = check_output_path(path)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        # The temporary name keeps at most 100 bytes of the real one, so it fits the
        # folder's name limit whenever the real name does.
        stem = os.fsdecode(os.fsencode(path.name)[:100]) if len(os.fsencode(path.name)) > 100 \
            else path.name
        fd, tmp = tempfile.mkstemp(prefix=f".{stem}.", suffix=".part", dir=path.parent)
    except (OSError, UnicodeDecodeError) as exc:
        raise X3DError(f"cannot write {given}: {getattr(exc, 'strerror', None) or exc}") \
            from None
    os.close(fd)
    os.chmod(tmp, 0o666 & ~_UMASK)
    try:
        write(tmp)
        check_output_path(path)                   # nothing else took the name meanwhile
        try:
            os.replace(tmp, path)
        except OSError as exc:
            raise X3DError(f"cannot write {given}: {exc.strerror or exc}") from None
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise


def to_8bit_image(color: np.ndarray, alpha: np.ndarray | None = None) -> np.ndarray:
    """(h, w, 3) linear colour (and optional (h, w) alpha) → (h, w, 3|4) uint8 image.

    Channels past the third of ``color`` are ignored; alpha, when given, is the
    fourth channel, quantised like the colour (:func:`to_8bit`).
    """
    data = to_8bit(np.asarray(color)[..., :3])
    if alpha is not None:
        data = np.concatenate([data, to_8bit(np.asarray(alpha)[..., None])], axis=-1)
    return data


# -- encoders ------------------------------------------------------------------------------
def _pillow_image(image: np.ndarray) -> Image.Image:
    """(h, w, 3) or (h, w, 4) uint8 → a pillow image in mode RGB or RGBA.

    The one frame conversion of every pillow-written format, still or animated.
    """
    image = np.asarray(image)
    if image.dtype != np.uint8 or image.ndim != 3 or image.shape[-1] not in (3, 4):
        raise ValueError(f"an image to encode is an (h, w, 3) or (h, w, 4) uint8 array, "
                         f"not {image.shape} {image.dtype}")
    return Image.fromarray(image, "RGBA" if image.shape[-1] == 4 else "RGB")


def _encode_png(image: np.ndarray, fh: BinaryIO, **options) -> None:
    """(h, w, 3|4) uint8 → an 8-bit RGB or RGBA PNG written to ``fh``.

    options : pillow's PNG options (``compress_level``, …); none gives today's files.
    """
    _pillow_image(image).save(fh, format="PNG", **options)


#: An encoder writes one image, an (h, w, 3|4) uint8 array, to a binary file.
Encoder = Callable[..., None]

#: Still formats: file suffix (lower case, with the dot) → its encoder.
ENCODERS: dict[str, Encoder] = {".png": _encode_png}


def _suffix(format) -> str:
    """".png", "png", "PNG" or a path ending in .png → ".png" (a path without one → "")."""
    text = str(format).lower()
    if "/" in text or os.sep in text or isinstance(format, os.PathLike):
        return Path(text).suffix
    if text.startswith("."):
        return text
    return "." + text if "." not in text else Path(text).suffix


def _unknown(suffix: str, what: str, table: dict) -> X3DError:
    name = suffix or "a name without a suffix as"
    return X3DError(f"cannot write {name} {what} (formats: {', '.join(sorted(table))})")


def _encoder(format) -> Encoder:
    suffix = _suffix(format)
    try:
        return ENCODERS[suffix]
    except KeyError:
        raise _unknown(suffix, "images", ENCODERS) from None


def encode(image: np.ndarray, format=".png", **options) -> bytes:
    """The file bytes of an (h, w, 3) RGB or (h, w, 4) RGBA uint8 ``image``.

    format : a file suffix (".png", "png") or a path; options go to its encoder.
    Raises X3DError for a format without an encoder, ValueError for another array.
    """
    buffer = io.BytesIO()
    _encoder(format)(image, buffer, **options)
    return buffer.getvalue()


def write_image(path, image: np.ndarray, format=None, **options) -> None:
    """Write an (h, w, 3|4) uint8 ``image`` to ``path`` atomically (:func:`atomic_write`).

    format : the file suffix to encode as (default: ``path``'s own suffix); the
    bytes are those of :func:`encode`.
    """
    encoder = _encoder(path if format is None else format)

    def write(tmp):
        with open(tmp, "wb") as fh:
            encoder(image, fh, **options)
    atomic_write(path, write)


@dataclasses.dataclass(frozen=True)
class Animation:
    """An animated container: its pillow format, whether frames keep alpha, the time
    unit its frame durations are stored in (ms) and pillow options it is saved with."""

    format: str
    alpha: bool
    unit_ms: int = 1
    options: tuple = ()


#: Animated formats: file suffix → container (GIF counts centiseconds; WebP is lossless).
ANIMATIONS: dict[str, Animation] = {
    ".gif": Animation("GIF", False, unit_ms=10),
    ".apng": Animation("PNG", True),
    ".webp": Animation("WEBP", True, options=(("lossless", True),)),
}


def _animation(format) -> Animation:
    suffix = _suffix(format)
    try:
        return ANIMATIONS[suffix]
    except KeyError:
        raise _unknown(suffix, "animations", ANIMATIONS) from None


def _encode_animation(frames, format, durations_ms, fh: BinaryIO) -> None:
    container = _animation(format)
    images = [_pillow_image(frame) for frame in frames]
    if not images:
        raise X3DError("no frames to write")
    durations = [int(d) for d in durations_ms]
    if len(durations) != len(images):
        raise ValueError(f"{len(images)} frames but {len(durations)} durations")
    if not container.alpha and any(im.mode == "RGBA" for im in images):
        raise X3DError(f"{_suffix(format)} has no alpha channel")
    images[0].save(fh, format=container.format, save_all=True, append_images=images[1:],
                   loop=0, duration=durations, **dict(container.options))


def encode_animation(frames, format, durations_ms) -> bytes:
    """The bytes of an animated file that loops forever.

    frames : (h, w, 3|4) uint8 images, all the same size (RGBA only where the
        container has alpha, :data:`ANIMATIONS`).
    format : a suffix in :data:`ANIMATIONS` (".gif", ".apng", ".webp") or a path.
    durations_ms : per-frame display time in ms, multiples of the container's
        ``unit_ms`` to be stored exactly.
    """
    buffer = io.BytesIO()
    _encode_animation(frames, format, durations_ms, buffer)
    return buffer.getvalue()


def write_animation(path, frames, durations_ms, format=None) -> None:
    """Write :func:`encode_animation`'s file to ``path`` atomically (format: default
    ``path``'s suffix)."""
    format = path if format is None else format
    _animation(format)

    def write(tmp):
        with open(tmp, "wb") as fh:
            _encode_animation(frames, format, durations_ms, fh)
    atomic_write(path, write)


def save_png(image: np.ndarray, path, alpha: np.ndarray | None = None) -> None:
    """Write (h, w, 3) linear values (and optional (h, w) alpha) as an 8-bit PNG.

    The file is a PNG whatever ``path``'s suffix (:func:`write_image` as ".png").
    """
    write_image(path, to_8bit_image(image, alpha), ".png")


def load_png(path) -> np.ndarray:
    """(h, w, 3) uint8 of an image file (alpha dropped)."""
    with Image.open(path) as im:
        return np.asarray(im.convert("RGB"))
