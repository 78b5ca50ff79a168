"""Reading image files into arrays: the one place textures are decoded (pillow),
with the size limit checked first."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from x3dtrace.model.errors import X3DError, warn

#: Largest texture side accepted; larger images are an error (memory bound).
MAX_TEXTURE_SIDE = 8192


def read_image(path: Path, loc, label) -> np.ndarray:
    """(h, w, c) float64, row 0 at the bottom, from a PNG/JPEG/GIF file.

    Modes: L → 1 channel, LA → 2, RGB → 3, RGBA → 4; palette images keep
    their transparency as alpha; 16-bit and float greys are scaled to [0, 1].
    Raises :class:`X3DError` for unreadable or oversized images.
    """
    from PIL import Image, UnidentifiedImageError

    try:
        with Image.open(path) as im:
            w, h = im.size
            if w > MAX_TEXTURE_SIDE or h > MAX_TEXTURE_SIDE:
                raise X3DError(f"texture {path.name} is {w}x{h}, over the limit of "
                               f"{MAX_TEXTURE_SIDE} per side", loc, label, "url")
            mode = im.mode
            if mode == "P":
                im = im.convert("RGBA" if "transparency" in im.info else "RGB")
            elif mode in ("I;16", "I;16B", "I;16L", "I", "F"):
                data = np.asarray(im, dtype=np.float64)
                scale = 65535.0 if mode.startswith("I;16") or data.max() > 255 else 255.0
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
    except (UnidentifiedImageError, OSError, SyntaxError, ValueError) as exc:
        raise X3DError(f"cannot read texture {path.name}: {exc}", loc, label, "url") from None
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
