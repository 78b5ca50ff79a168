"""Image output: quantisation, the one encoder of each image format, and metadata.

8-bit value = round(clamp(I, 0, 1)·255) (X3D-NOTES, project decisions), and a 16-bit
value round(clamp(I, 0, 1)·65535), the same mapping at 16 bits (:func:`to_8bit`,
:func:`to_16bit`); EXR keeps the linear values as they are, float32 (or half floats),
unclamped.  A file is written to a temporary name in the target folder and renamed
over the target only when complete, so an interrupted write never leaves a partial
image and an existing file is replaced only by a whole one.

Formats
-------
The file suffix decides the format (:data:`FORMATS`; :func:`output_spec` checks a
path, a bit depth, a quality and alpha before any work):

=========== ============ ===================== ======= =========================
suffix      bit depths   alpha                 quality metadata
=========== ============ ===================== ======= =========================
.png        8 (default), yes                   no      tEXt Software, iTXt x3dtrace
            16
.jpg .jpeg  8            no                    1-100   EXIF ImageDescription
.webp       8            yes                   1-100   EXIF ImageDescription
.tif .tiff  8, 16        yes                   no      ImageDescription tag
.exr        32 (float,   yes                   no      header attribute x3dtrace
            default), 16
            (half)
=========== ============ ===================== ======= =========================

Metadata is one JSON object (:func:`x3dtrace.output.metadata.render_metadata` makes
the one of a render: scene, time, spp, viewpoint, options digest, size, x3dtrace
version); :func:`read_metadata` reads it back from any of these files, whatever its
name.  EXR needs the ``OpenEXR`` package (the ``exr`` extra).

Encoders
--------
An image is an (h, w, 3) RGB or (h, w, 4) RGBA array: uint8, uint16 (PNG, TIFF) or
float32/float16 (EXR).  :func:`pixels` makes one from linear colour and alpha for an
:class:`OutputSpec`; :func:`encode` turns it into the bytes of a file and
:func:`write_image` writes those atomically; both look the encoder up by file suffix in
:data:`ENCODERS`.  :func:`save` (``x3dtrace.save``) is the three in one.  Stills,
sequence frame files, the passes' pictures, the comparison's heat map and the
cluster's frames all come through here, so each format is written one way.
Animated files (.gif, .apng, .webp) are :func:`encode_animation` /
:func:`write_animation`, from the same frame conversion; :data:`ANIMATIONS`
says what each container holds.  A GIF's frames share one palette made from all the
frames and are dithered (:func:`gif_palette`).
"""

from __future__ import annotations

import dataclasses
import io
import json
import os
import stat
import struct
from collections.abc import Callable
from pathlib import Path
from typing import BinaryIO

import numpy as np
from PIL import Image

from x3dtrace._version import __version__
from x3dtrace.model.errors import X3DError
from x3dtrace.output import writers

#: Rows converted at a time by :func:`to_8bit` (bounds its float64 temporaries).
_BLOCK_ROWS = 256


def _quantise(image, top: int, dtype) -> np.ndarray:
    """(h, w, c) float linear values → round(clamp(I, 0, 1)·top) as ``dtype``; NaN → 0."""
    image = np.asarray(image)
    out = np.empty(image.shape, dtype)
    rows = image.shape[0] if image.ndim else 1
    for r0 in range(0, max(rows, 1), _BLOCK_ROWS):
        block = np.array(image[r0:r0 + _BLOCK_ROWS], dtype=np.float64)
        np.nan_to_num(block, copy=False, nan=0.0, posinf=1.0, neginf=0.0)
        np.clip(block, 0.0, 1.0, out=block)
        block *= float(top)
        np.rint(block, out=block)
        out[r0:r0 + _BLOCK_ROWS] = block
    return out


def to_8bit(image: np.ndarray) -> np.ndarray:
    """(h, w, c) float linear values → (h, w, c) uint8, round(clamp·255); NaN → 0.

    Converted in blocks of rows, so a 4096² image needs a few MB of float64
    temporaries rather than a full-size copy.
    """
    return _quantise(image, 255, np.uint8)


def to_16bit(image: np.ndarray) -> np.ndarray:
    """(h, w, c) float linear values → (h, w, c) uint16, round(clamp·65535); NaN → 0
    (:func:`to_8bit` at 16 bits)."""
    return _quantise(image, 65535, np.uint16)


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
    if protected and info is not None:   # a name that does not exist is no file read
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
        fd, tmp = _create_temporary(path.parent, f".{stem}.", ".part")
    except (OSError, UnicodeDecodeError) as exc:
        raise X3DError(f"cannot write {given}: {getattr(exc, 'strerror', None) or exc}") \
            from None
    os.close(fd)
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



def _create_temporary(folder: Path, prefix: str, suffix: str) -> tuple[int, str]:
    """A new file ``folder/prefix<random>suffix`` created exclusively (as mkstemp does,
    without importing tempfile and random on every render), with the usual permissions
    (0666 less the umask): (open descriptor, path)."""
    flags = os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_CLOEXEC", 0)
    for _ in range(100):
        name = os.path.join(folder, f"{prefix}{os.urandom(6).hex()}{suffix}")
        try:
            fd = os.open(name, flags, 0o666)
        except FileExistsError:
            continue
        os.fchmod(fd, 0o666 & ~_UMASK)            # the mode given to open is less the umask
        return fd, name
    raise FileExistsError(f"no free temporary name in {folder}")


def _stack(color, alpha, convert) -> np.ndarray:
    data = convert(np.asarray(color)[..., :3])
    if alpha is not None:
        data = np.concatenate([data, convert(np.asarray(alpha)[..., None])], axis=-1)
    return data


def to_8bit_image(color: np.ndarray, alpha: np.ndarray | None = None) -> np.ndarray:
    """(h, w, 3) linear colour (and optional (h, w) alpha) → (h, w, 3|4) uint8 image.

    Channels past the third of ``color`` are ignored; alpha, when given, is the
    fourth channel, quantised like the colour (:func:`to_8bit`).
    """
    return _stack(color, alpha, to_8bit)


def to_16bit_image(color: np.ndarray, alpha: np.ndarray | None = None) -> np.ndarray:
    """:func:`to_8bit_image` at 16 bits: (h, w, 3|4) uint16 (:func:`to_16bit`)."""
    return _stack(color, alpha, to_16bit)


# -- formats -------------------------------------------------------------------------------
@dataclasses.dataclass(frozen=True)
class ImageFormat:
    """A still format: its name and short code, the bit depths it holds (the first is
    the default), whether it keeps alpha, takes a quality (1-100) or holds floats, and
    the extra (``pip install 'x3dtrace[EXTRA]'``) its encoder needs."""

    name: str
    code: str
    depths: tuple[int, ...]
    alpha: bool = True
    quality: bool = False
    floats: bool = False
    extra: str | None = None


_PNG = ImageFormat("PNG", "png", (8, 16))
_JPEG = ImageFormat("JPEG", "jpeg", (8,), alpha=False, quality=True)
_WEBP = ImageFormat("WebP", "webp", (8,), quality=True)
_TIFF = ImageFormat("TIFF", "tiff", (8, 16))
_EXR = ImageFormat("OpenEXR", "exr", (32, 16), floats=True, extra="exr")

#: Still formats: file suffix (lower case, with the dot) → its format.
FORMATS: dict[str, ImageFormat] = {".png": _PNG, ".jpg": _JPEG, ".jpeg": _JPEG,
                                   ".webp": _WEBP, ".tif": _TIFF, ".tiff": _TIFF,
                                   ".exr": _EXR}
#: JPEG's and WebP's quality when none is given (Blender's default too).
DEFAULT_QUALITY = 90
#: The name of the metadata: PNG text keyword, EXR header attribute, JSON marker.
METADATA_KEY = "x3dtrace"
EXR_MAGIC = b"\x76\x2f\x31\x01"
EXR_HINT = "writing .exr needs the OpenEXR package: pip install 'x3dtrace[exr]'"


@dataclasses.dataclass(frozen=True)
class OutputSpec:
    """How a still is encoded: the file suffix, the bit depth (8 or 16; EXR 32 = float,
    16 = half) and the quality (JPEG, WebP; else None).  Made by :func:`output_spec`,
    which checks it; picklable (workers and cluster tasks receive it)."""

    suffix: str = ".png"
    bit_depth: int = 8
    quality: int | None = None

    @property
    def format(self) -> ImageFormat:
        return FORMATS[self.suffix]

    @property
    def key(self) -> str:
        """``png8``, ``jpeg8q90``, ``exr32``: the encoding, as the options digest records it."""
        quality = "" if self.quality is None else f"q{self.quality}"
        return f"{self.format.code}{self.bit_depth}{quality}"


def _formats_list() -> str:
    return ", ".join(sorted(FORMATS))


def output_spec(path, bit_depth: int | None = None, quality: int | None = None,
                alpha: bool = False) -> OutputSpec:
    """The :class:`OutputSpec` of a still written to ``path``, from its suffix; an
    X3DError naming ``path`` for a suffix that is no format of :data:`FORMATS`, a bit
    depth or a quality the format does not take, alpha in a format without it, or a
    missing optional package (EXR) — before any work.

    bit_depth : None (the format's default: 8, EXR 32) or one of the format's depths.
    quality : None (JPEG and WebP: :data:`DEFAULT_QUALITY`) or 1-100 (JPEG, WebP only).
    """
    given = os.fspath(path)
    suffix = Path(given).suffix.lower()
    if not suffix:
        raise X3DError(f"cannot write {given}: no file suffix to say the image format "
                       f"(use one of {_formats_list()})")
    fmt = FORMATS.get(suffix)
    if fmt is None:
        raise X3DError(f"cannot write {given}: {suffix} is not an image format x3dtrace "
                       f"writes (use one of {_formats_list()})")
    depth = fmt.depths[0] if bit_depth is None else int(bit_depth)
    if depth not in fmt.depths:
        deep = ", ".join(s for s, f in FORMATS.items() if depth in f.depths) or "none"
        raise X3DError(f"cannot write {given}: {fmt.name} holds "
                       f"{' or '.join(map(str, fmt.depths))} bits per channel, not {depth} "
                       f"({depth} bits: {deep})")
    if quality is not None:
        if not fmt.quality:
            raise X3DError(f"cannot write {given}: a quality applies to JPEG and WebP, not "
                           f"{fmt.name} (leave it out)")
        if isinstance(quality, bool) or int(quality) != quality or not 1 <= quality <= 100:
            raise X3DError(f"cannot write {given}: the quality is a whole number from 1 to "
                           f"100, not {quality}")
        quality = int(quality)
    elif fmt.quality:
        quality = DEFAULT_QUALITY
    if alpha and not fmt.alpha:
        with_alpha = ", ".join(s for s, f in FORMATS.items() if f.alpha)
        raise X3DError(f"cannot write {given}: {fmt.name} has no alpha channel (with "
                       f"alpha: {with_alpha})")
    if fmt.extra == "exr":
        _openexr()
    return OutputSpec(suffix, depth, quality)


def _openexr():
    try:
        import OpenEXR
    except ImportError:
        raise X3DError(EXR_HINT) from None
    return OpenEXR


def pixels(color: np.ndarray, alpha: np.ndarray | None, spec: OutputSpec) -> np.ndarray:
    """The image ``spec`` encodes of (h, w, 3) linear ``color`` and optional (h, w)
    ``alpha``: (h, w, 3|4) uint8 or uint16 (:func:`to_8bit_image`, :func:`to_16bit_image`),
    or for EXR float32 (float16 at 16 bits), the values as they are."""
    if spec.format.floats:
        dtype = np.float32 if spec.bit_depth == 32 else np.float16
        return _stack(color, alpha, lambda a: np.asarray(a, dtype))
    return to_16bit_image(color, alpha) if spec.bit_depth == 16 else to_8bit_image(color, alpha)


def metadata_text(metadata: dict) -> str:
    """The JSON text stored in a file: ``metadata`` with ``"x3dtrace": version`` first
    filled in (it marks the text as x3dtrace's), keys sorted, ASCII only."""
    return json.dumps({METADATA_KEY: __version__, **metadata}, sort_keys=True,
                      ensure_ascii=True, separators=(",", ":"), default=str)


def _software() -> str:
    return f"x3dtrace {__version__}"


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


def _exif(metadata: dict | None) -> bytes | None:
    if metadata is None:
        return None
    exif = Image.Exif()
    exif[0x010E] = metadata_text(metadata)               # ImageDescription
    exif[0x0131] = _software()                           # Software
    return exif.tobytes()


def _encode_png(image: np.ndarray, fh: BinaryIO, metadata: dict | None = None,
                **options) -> None:
    """(h, w, 3|4) uint8 or uint16 → an RGB or RGBA PNG of 8 or 16 bits written to ``fh``.

    metadata : stored as the tEXt chunk ``x3dtrace`` (JSON, :func:`metadata_text`) with
    ``Software``; options : pillow's PNG options (``compress_level``, …) for 8 bits.
    """
    image = np.asarray(image)
    text = None if metadata is None else {"Software": _software(),
                                          METADATA_KEY: metadata_text(metadata)}
    if image.dtype == np.uint16:
        writers.write_png(image, fh, text)
        return
    if text is not None:
        from PIL.PngImagePlugin import PngInfo

        info = PngInfo()
        for key, value in text.items():
            info.add_text(key, value)
        options = {**options, "pnginfo": info}
    _pillow_image(image).save(fh, format="PNG", **options)


def _encode_jpeg(image: np.ndarray, fh: BinaryIO, metadata: dict | None = None,
                 quality: int | None = None, **options) -> None:
    """(h, w, 3) uint8 → a JPEG (metadata in EXIF ImageDescription, with Software)."""
    image = np.asarray(image)
    if image.ndim == 3 and image.shape[-1] == 4:
        raise X3DError("JPEG has no alpha channel")
    exif = _exif(metadata)
    if exif is not None:
        options = {**options, "exif": exif}
    _pillow_image(image).save(fh, format="JPEG", quality=quality or DEFAULT_QUALITY,
                              **options)


def _encode_webp(image: np.ndarray, fh: BinaryIO, metadata: dict | None = None,
                 quality: int | None = None, **options) -> None:
    """(h, w, 3|4) uint8 → a lossy WebP (metadata in EXIF ImageDescription)."""
    exif = _exif(metadata)
    if exif is not None:
        options = {**options, "exif": exif}
    _pillow_image(image).save(fh, format="WEBP", quality=quality or DEFAULT_QUALITY,
                              **options)


def _encode_tiff(image: np.ndarray, fh: BinaryIO, metadata: dict | None = None) -> None:
    """(h, w, 3|4) uint8 or uint16 → a deflate TIFF of 8 or 16 bits
    (:func:`x3dtrace.output.writers.write_tiff`; metadata in ImageDescription)."""
    writers.write_tiff(np.asarray(image), fh,
                       None if metadata is None else metadata_text(metadata),
                       None if metadata is None else _software())


def _encode_exr(image: np.ndarray, fh: BinaryIO, metadata: dict | None = None) -> None:
    """(h, w, 3|4) float32 or float16 → an OpenEXR file with channels R, G, B (, A)."""
    image = np.asarray(image)
    if image.ndim != 3 or image.shape[-1] not in (3, 4) or image.dtype not in (np.float32,
                                                                              np.float16):
        raise ValueError(f"an EXR image is an (h, w, 3) or (h, w, 4) float32 or float16 "
                         f"array, not {image.shape} {image.dtype}")
    write_channels(fh, {name: image[..., i] for i, name in enumerate("RGBA"[:image.shape[-1]])},
                   metadata)


def write_channels(fh: BinaryIO, channels: dict, metadata: dict | None = None) -> None:
    """Write an OpenEXR file of ``channels`` {name: (h, w) float32, float16 or uint32} to
    the binary file ``fh`` (ZIP compression, lossless; scan lines).

    metadata : stored as the string attribute ``x3dtrace`` of the header (JSON).
    """
    exr = _openexr()
    header = {"compression": exr.ZIP_COMPRESSION, "type": exr.scanlineimage}
    if metadata is not None:
        header[METADATA_KEY] = metadata_text(metadata)
    arrays = {}
    for name, values in channels.items():
        values = np.asarray(values)
        if values.dtype not in (np.float32, np.float16, np.uint32) or values.ndim != 2:
            raise ValueError(f"an EXR channel is an (h, w) float32, float16 or uint32 array, "
                             f"not {values.shape} {values.dtype} ({name})")
        arrays[name] = np.ascontiguousarray(values)
    try:
        exr.File(header, arrays).write(fh)
    except TypeError:                           # bindings that write to a named file only
        import tempfile

        with tempfile.TemporaryDirectory() as folder:
            name = os.path.join(folder, "image.exr")
            exr.File(header, arrays).write(name)
            fh.write(Path(name).read_bytes())


#: An encoder writes one image array to a binary file.
Encoder = Callable[..., None]

#: Still formats: file suffix (lower case, with the dot) → its encoder.
ENCODERS: dict[str, Encoder] = {".png": _encode_png, ".jpg": _encode_jpeg,
                                ".jpeg": _encode_jpeg, ".webp": _encode_webp,
                                ".tif": _encode_tiff, ".tiff": _encode_tiff,
                                ".exr": _encode_exr}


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


def _encoder(format) -> tuple[str, Encoder]:
    suffix = _suffix(format)
    try:
        return suffix, ENCODERS[suffix]
    except KeyError:
        raise _unknown(suffix, "images", ENCODERS) from None


def _check_array(image: np.ndarray, suffix: str) -> None:
    """ValueError unless ``image`` is an (h, w, 3|4) array of a type the format holds."""
    fmt = FORMATS[suffix]
    kinds = ((np.float32, np.float16) if fmt.floats else
             (np.uint8, np.uint16) if 16 in fmt.depths else (np.uint8,))
    names = " or ".join(np.dtype(k).name for k in kinds)
    if image.ndim != 3 or image.shape[-1] not in (3, 4) or image.dtype not in kinds:
        raise ValueError(f"an image to encode as {fmt.name} is an (h, w, 3) or (h, w, 4) "
                         f"{names} array, not {image.shape} {image.dtype}")


def _write(encoder: Encoder, suffix: str, image, fh: BinaryIO, metadata, quality, options):
    image = np.asarray(image)
    _check_array(image, suffix)
    if quality is not None:
        options = {**options, "quality": quality}
    encoder(image, fh, metadata=metadata, **options)


def encode(image: np.ndarray, format=".png", *, metadata: dict | None = None,
           quality: int | None = None, **options) -> bytes:
    """The file bytes of an (h, w, 3) RGB or (h, w, 4) RGBA ``image``: uint8, uint16
    (PNG, TIFF: 16 bits) or float32/float16 (EXR).

    format : a file suffix (".png", "png") or a path; metadata : a JSON-able dict the
    file carries (:func:`read_metadata`); quality : JPEG and WebP; options go to the
    encoder.  Raises X3DError for a format without an encoder, ValueError for an array
    the format does not hold.
    """
    suffix, encoder = _encoder(format)
    buffer = io.BytesIO()
    _write(encoder, suffix, image, buffer, metadata, quality, options)
    return buffer.getvalue()


def write_image(path, image: np.ndarray, format=None, *, metadata: dict | None = None,
                quality: int | None = None, **options) -> None:
    """Write ``image`` to ``path`` atomically (:func:`atomic_write`).

    format : the file suffix to encode as (default: ``path``'s own suffix); the
    bytes are those of :func:`encode`.
    """
    suffix, encoder = _encoder(path if format is None else format)
    image = np.asarray(image)
    _check_array(image, suffix)

    def write(tmp):
        with open(tmp, "wb") as fh:
            _write(encoder, suffix, image, fh, metadata, quality, options)
    atomic_write(path, write)


def encode_still(color: np.ndarray, spec: OutputSpec, alpha: np.ndarray | None = None,
                 metadata: dict | None = None) -> bytes:
    """The file bytes of linear ``color`` (and ``alpha``) encoded as ``spec`` says."""
    return encode(pixels(color, alpha, spec), spec.suffix, metadata=metadata,
                  quality=spec.quality)


def write_still(path, color: np.ndarray, spec: OutputSpec, alpha: np.ndarray | None = None,
                metadata: dict | None = None) -> None:
    """Write :func:`encode_still`'s file to ``path`` atomically."""
    write_image(path, pixels(color, alpha, spec), spec.suffix, metadata=metadata,
                quality=spec.quality)


def save(image: np.ndarray, path, *, alpha: np.ndarray | None = None,
         bit_depth: int | None = None, quality: int | None = None,
         metadata: dict | None = None) -> Path:
    """Write (h, w, 3) linear ``image`` (and optional (h, w) ``alpha``) to ``path`` in the
    format its suffix names (module table): .png 8 or 16 bits, .jpg/.jpeg and .webp with
    ``quality``, .tif/.tiff 8 or 16 bits, .exr float32 (16: half) linear and unclamped.

    >>> x3dtrace.save(scene.render(320, 240), "cube.exr")
    >>> x3dtrace.save(image, "cube.png", bit_depth=16, metadata={"note": "first try"})

    metadata : a JSON-able dict stored in the file with the x3dtrace version (None: the
    version alone); :func:`read_metadata` reads it back.  Everything is checked before
    anything is written (:func:`output_spec`); the file is written atomically.  Returns
    the path.
    """
    spec = output_spec(path, bit_depth, quality, alpha is not None)
    write_still(path, image, spec, alpha, {} if metadata is None else metadata)
    return Path(path)


def read_metadata(path) -> dict:
    """The metadata x3dtrace stored in an image file (:func:`save`, ``render``,
    ``animate``): a dict, {} when the file has none.  The format is found from the
    file's first bytes (PNG, JPEG, WebP, TIFF, OpenEXR), not its name.  Raises X3DError
    naming ``path`` when it cannot be read or is none of these.
    """
    given = os.fspath(path)
    try:
        with open(path, "rb") as fh:
            head = fh.read(12)
            fh.seek(0)
            if head.startswith(writers.PNG_SIGNATURE):
                text = writers.png_text(fh).get(METADATA_KEY)
            elif head[:4] in (writers.TIFF_LE, writers.TIFF_BE):
                text = writers.tiff_text(fh).get(0x010E)
            elif head[:3] == b"\xff\xd8\xff" or (head[:4] == b"RIFF" and head[8:] == b"WEBP"):
                with Image.open(fh) as im:
                    text = im.getexif().get(0x010E)
            elif head[:4] == EXR_MAGIC:
                try:
                    header = _openexr().File(given, header_only=True).header()
                except RuntimeError:
                    raise ValueError("not a readable OpenEXR file") from None
                text = header.get(METADATA_KEY)
            else:
                raise X3DError(f"cannot read the metadata of {given}: it is not a PNG, "
                               "JPEG, WebP, TIFF or OpenEXR file")
    except OSError as exc:
        raise X3DError(f"cannot read {given}: {exc.strerror or exc}") from None
    except (ValueError, EOFError, UnicodeDecodeError, struct.error) as exc:
        raise X3DError(f"cannot read the metadata of {given}: {exc}") from None
    if not isinstance(text, str):
        return {}
    try:
        value = json.loads(text)
    except ValueError:
        return {}                                       # another program's description
    return value if isinstance(value, dict) and METADATA_KEY in value else {}


# -- animations ----------------------------------------------------------------------------
@dataclasses.dataclass(frozen=True)
class Animation:
    """An animated container: its pillow format, whether frames keep alpha, the time
    unit its frame durations are stored in (ms), pillow options it is saved with,
    whether it takes a quality (lossy WebP then) and the longest frame it can store
    (ms: GIF's delay is 16 bits of 1/100 s, APNG's 16 bits over 1000, WebP's 24 bits)."""

    format: str
    alpha: bool
    unit_ms: int = 1
    options: tuple = ()
    quality: bool = False
    max_frame_ms: int = 65535


#: Animated formats: file suffix → container (GIF counts centiseconds and shares one
#: dithered palette, :mod:`x3dtrace.output.palette`; WebP is lossless unless given a
#: quality).
ANIMATIONS: dict[str, Animation] = {
    ".gif": Animation("GIF", False, unit_ms=10, max_frame_ms=655350),
    ".apng": Animation("PNG", True, max_frame_ms=65535),
    ".webp": Animation("WEBP", True, options=(("lossless", True),), quality=True,
                       max_frame_ms=16777215),
}


def _animation(format) -> Animation:
    suffix = _suffix(format)
    try:
        return ANIMATIONS[suffix]
    except KeyError:
        raise _unknown(suffix, "animations", ANIMATIONS) from None


def _encode_animation(frames, format, durations_ms, fh: BinaryIO,
                      quality: int | None = None) -> None:
    container = _animation(format)
    frames = list(frames)
    images = [_pillow_image(frame) for frame in frames]
    if not images:
        raise X3DError("no frames to write")
    durations = [int(d) for d in durations_ms]
    if len(durations) != len(images):
        raise ValueError(f"{len(images)} frames but {len(durations)} durations")
    if not container.alpha and any(im.mode == "RGBA" for im in images):
        raise X3DError(f"{_suffix(format)} has no alpha channel")
    options = dict(container.options)
    if quality is not None:
        if not container.quality:
            raise X3DError(f"a quality applies to .webp animations, not {_suffix(format)}")
        options.update(lossless=False, quality=int(quality))
    if container.format == "GIF":
        from x3dtrace.output.palette import gif_frames

        images = gif_frames(frames)
    images[0].save(fh, format=container.format, save_all=True, append_images=images[1:],
                   loop=0, duration=durations, **options)


def encode_animation(frames, format, durations_ms, quality: int | None = None) -> bytes:
    """The bytes of an animated file that loops forever.

    frames : (h, w, 3|4) uint8 images, all the same size (RGBA only where the
        container has alpha, :data:`ANIMATIONS`).
    format : a suffix in :data:`ANIMATIONS` (".gif", ".apng", ".webp") or a path.
    durations_ms : per-frame display time in ms, multiples of the container's
        ``unit_ms`` to be stored exactly.
    quality : 1-100 makes a .webp lossy (default: lossless).
    """
    buffer = io.BytesIO()
    _encode_animation(frames, format, durations_ms, buffer, quality)
    return buffer.getvalue()


def write_animation(path, frames, durations_ms, format=None,
                    quality: int | None = None) -> None:
    """Write :func:`encode_animation`'s file to ``path`` atomically (format: default
    ``path``'s suffix)."""
    format = path if format is None else format
    _animation(format)

    def write(tmp):
        with open(tmp, "wb") as fh:
            _encode_animation(frames, format, durations_ms, fh, quality)
    atomic_write(path, write)


def save_png(image: np.ndarray, path, alpha: np.ndarray | None = None,
             metadata: dict | None = None) -> None:
    """Write (h, w, 3) linear values (and optional (h, w) alpha) as an 8-bit PNG.

    The file is a PNG whatever ``path``'s suffix, but a suffix that names another
    format (``still.jpg``) is an X3DError: :func:`save` writes that format.
    """
    suffix = Path(os.fspath(path)).suffix.lower()
    if suffix in FORMATS and suffix != ".png":
        raise X3DError(f"cannot write {os.fspath(path)}: save_png writes PNG, and the name "
                       f"says {FORMATS[suffix].name}; x3dtrace.save(image, path) writes the "
                       "format the suffix names")
    write_image(path, to_8bit_image(image, alpha), ".png", metadata=metadata)


def load_png(path) -> np.ndarray:
    """(h, w, 3) uint8 of an image file (alpha dropped)."""
    with Image.open(path) as im:
        return np.asarray(im.convert("RGB"))
