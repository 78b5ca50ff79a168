"""Reading image files into arrays: the one place textures are decoded (pillow),
with the size limit checked first.

Image files are untrusted input: a 40-byte PNG or GIF can declare gigapixels.  Every
image is sized from its header (:func:`check_image_size`: pillow's ``Image.open`` reads
only the header) and refused over :data:`MAX_TEXTURE_SIDE` per side or
:data:`MAX_TEXELS` texels before a pixel is decoded; pillow's own decompression-bomb
guard (``DecompressionBombError`` / ``DecompressionBombWarning``) becomes the same
error.
"""

from __future__ import annotations

import contextlib
import dataclasses
import re
import struct
import warnings
from pathlib import Path

import numpy as np

from x3dtrace.model.errors import FileLoc, X3DError, warn

#: Largest texture side accepted; larger images are an error (memory bound).
MAX_TEXTURE_SIDE = 8192

#: Most texels (width × height, × frames where the caller counts frames) an image file
#: may declare: 8192² = 67,108,864.  A decoded texture takes 8 bytes per channel and a
#: third more for its mip maps, so an RGBA texture at this limit takes about 2.9 GB.
MAX_TEXELS = MAX_TEXTURE_SIDE * MAX_TEXTURE_SIDE

#: Exceptions pillow's format plugins raise for a malformed header (besides OSError).
_HEADER_ERRORS = (OSError, SyntaxError, ValueError, EOFError, struct.error, IndexError,
                  KeyError, TypeError, ZeroDivisionError, OverflowError)


@dataclasses.dataclass(frozen=True)
class ImageHeader:
    """What an image file's header declares: ``width`` × ``height`` pixels, ``frames``
    frames (1 unless counted), pillow's ``format`` name (``"PNG"``, ``"GIF"`` …)."""

    width: int
    height: int
    frames: int
    format: str

    @property
    def texels(self) -> int:
        return self.width * self.height * self.frames


def check_image_size(path, limit: int = MAX_TEXELS, what: str = "image", loc=None,
                     node: str | None = None, field: str | None = "url",
                     frames: bool = False, max_side: int | None = MAX_TEXTURE_SIDE
                     ) -> ImageHeader:
    """The size an image file declares, read from its header only (nothing decoded),
    or an :class:`X3DError` when it is over the limits or unreadable.

    limit : most texels, width × height (× the frame count when ``frames``)
    what : what the file is, for the message ("texture", "MovieTexture", "reference
        image" …); the message names the file, and ``loc``/``node``/``field`` when given
        (without ``loc`` and ``node`` the file itself is the place)
    frames : count every frame of an animated file (GIF, APNG, WebP, TIFF pages)
    max_side : largest width or height (None: no per-side limit)

    Call it before decoding any image from outside (``compare`` for its inputs).
    """
    with _open_checked(path, limit, what, loc, node, field, frames, max_side) as (_, header):
        return header


@contextlib.contextmanager
def _open_checked(path, limit, what, loc, node, field, frames=False,
                  max_side=MAX_TEXTURE_SIDE):
    """``Image.open(path)`` with its header checked (:func:`check_image_size`):
    yields ``(image, header)``, nothing decoded yet; pillow's errors as X3DError."""
    from PIL import Image, UnidentifiedImageError

    path = Path(path)
    if loc is None and node is None:
        loc, field = FileLoc(str(path)), None
    name = path.name
    try:
        with warnings.catch_warnings():
            # Over MAX_TEXELS anyway; under pytest the warning would be an exception.
            warnings.simplefilter("ignore", Image.DecompressionBombWarning)
            im = Image.open(path)
        with im:
            w, h = (int(v) for v in im.size)
            count = 1
            if frames and w * h <= limit:
                count = max(int(getattr(im, "n_frames", 1) or 1), 1)
                im.seek(0)
            if max_side is not None and (w > max_side or h > max_side):
                raise X3DError(f"{what} {name} is {w}x{h}, over the limit of {max_side} "
                               "per side", loc, node, field)
            header = ImageHeader(w, h, count, im.format or "?")
            if header.texels > limit:
                each = f" × {count} frames" if count > 1 else ""
                raise X3DError(f"{what} {name} is {w}x{h}{each} = {header.texels} texels, "
                               f"over the limit of {limit}", loc, node, field)
            yield im, header
    except X3DError:
        raise
    except Image.DecompressionBombError as exc:
        count = re.search(r"\((\d+) pixels\)", str(exc))
        declared = f"{count.group(1)} pixels" if count else "too many pixels"
        raise X3DError(f"{what} {name} declares {declared} (a decompression bomb?), over the "
                       f"limit of {limit} texels", loc, node, field) from None
    except UnidentifiedImageError:
        raise X3DError(f"cannot read {what} {name}: not an image file pillow knows", loc,
                       node, field) from None
    except _HEADER_ERRORS as exc:
        raise X3DError(f"cannot read {what} {name}: {exc.__class__.__name__}: {exc}", loc,
                       node, field) from None


def read_image(path: Path, loc, label) -> np.ndarray:
    """(h, w, c) float64, row 0 at the bottom, from a PNG/JPEG/GIF file.

    Modes: L → 1 channel, LA → 2, RGB → 3, RGBA → 4; palette images keep
    their transparency as alpha; 16-bit and float greys are scaled to [0, 1].
    Raises :class:`X3DError` for unreadable or oversized images: the size is checked from
    the header (:func:`check_image_size`: :data:`MAX_TEXELS`, :data:`MAX_TEXTURE_SIDE`)
    before anything is decoded.
    """
    with _open_checked(path, MAX_TEXELS, "texture", loc, label, "url") as (im, _):
        mode = im.mode
        if mode == "P":
            im = im.convert("RGBA" if "transparency" in im.info else "RGB")
        elif mode in ("I;16", "I;16B", "I;16L", "I", "F"):
            data = np.asarray(im, dtype=np.float64)
            bad = ~np.isfinite(data)
            if bad.any():                 # a float image (TIFF, PFM) may hold NaN or inf
                warn(f"texture {path.name} has {int(bad.sum())} NaN or infinite texel(s); "
                     "read as 0", loc, label, "url")
                data = np.where(bad, 0.0, data)
            top = data.max() if data.size else 0.0
            scale = 65535.0 if mode.startswith("I;16") or top > 255 else 255.0
            return np.ascontiguousarray(np.clip(data / scale, 0, 1)[::-1, :, None])
        elif mode == "1":
            im = im.convert("L")
        elif mode in ("CMYK", "YCbCr", "LAB", "HSV"):
            im = im.convert("RGB")
        elif mode == "PA":
            im = im.convert("RGBA")
        elif mode not in ("L", "LA", "RGB", "RGBA"):
            raise X3DError(f"texture {path.name} has image mode {mode}, which x3dtrace "
                           "does not read", loc, label, "url")
        im = _to_srgb(im, path, loc, label)
        data = np.asarray(im, dtype=np.float64) / 255.0
    if data.ndim == 2:
        data = data[:, :, None]
    return np.ascontiguousarray(data[::-1])


def _to_srgb(im, path, loc, label):
    """Convert an RGB(A) image with an embedded ICC profile to sRGB, as browsers do.

    (The course's insper.png carries a "Generic RGB" profile: its red 215 0 27
    is 225 33 34 in sRGB, which is what X_ITE shows.)
    """
    icc = im.info.get("icc_profile")
    if not icc or im.mode not in ("RGB", "RGBA"):
        return im
    import io

    from PIL import ImageCms

    try:
        source = ImageCms.ImageCmsProfile(io.BytesIO(icc))
        rgb = ImageCms.profileToProfile(im.convert("RGB"), source,
                                        ImageCms.createProfile("sRGB"), outputMode="RGB")
    except (ImageCms.PyCMSError, OSError, ValueError) as exc:
        warn(f"texture {path.name}: its colour profile cannot be applied ({exc}); "
             "colours used as stored", loc, label, "url")
        return im
    if im.mode == "RGBA":
        rgb.putalpha(im.getchannel("A"))
    return rgb
