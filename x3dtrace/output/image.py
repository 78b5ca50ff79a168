"""Image output: 8-bit quantisation and PNG files written atomically.

8-bit value = round(clamp(I, 0, 1)·255) (X3D-NOTES, project decisions).  A
file is written to a temporary name in the target folder and renamed over
the target only when complete, so an interrupted write never leaves a
partial image and an existing file is replaced only by a whole one.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

import numpy as np
from PIL import Image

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


def atomic_write(path, write) -> None:
    """Call ``write(tmp_path)`` then rename the temporary file onto ``path``.

    The file gets the usual permissions (0666 less the umask), not mkstemp's 0600.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".part", dir=path.parent)
    os.close(fd)
    os.chmod(tmp, 0o666 & ~_UMASK)
    try:
        write(tmp)
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise


def save_png(image: np.ndarray, path, alpha: np.ndarray | None = None) -> None:
    """Write (h, w, 3) linear values (and optional (h, w) alpha) as an 8-bit PNG."""
    data = to_8bit(np.asarray(image)[..., :3])
    if alpha is not None:
        data = np.concatenate([data, to_8bit(np.asarray(alpha)[..., None])], axis=-1)
    mode = "RGBA" if data.shape[-1] == 4 else "RGB"
    atomic_write(path, lambda tmp: Image.fromarray(data, mode).save(tmp, format="PNG"))


def load_png(path) -> np.ndarray:
    """(h, w, 3) uint8 of an image file (alpha dropped)."""
    with Image.open(path) as im:
        return np.asarray(im.convert("RGB"))
