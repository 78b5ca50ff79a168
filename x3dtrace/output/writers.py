"""The byte-level writers pillow lacks, and the metadata readers of those formats.

Pillow writes 8-bit PNG but not 16-bit RGB or RGBA PNG, and no 16-bit RGB TIFF, so
these are written here, following the specifications directly:

* **PNG** (ISO/IEC 15948): signature, IHDR (bit depth 8 or 16, colour type 2 = RGB or
  6 = RGBA, no interlace), the text chunks (tEXt ``Software``, iTXt for the JSON
  metadata, so any Unicode path fits), IDAT (zlib; every row with filter type 1, Sub,
  which halves the size of a 16-bit render against filter 0), IEND.  Samples are
  big-endian.
* **TIFF** 6.0 baseline RGB: little-endian (``II*\\0``), one IFD, strips of
  :data:`TIFF_ROWS` rows compressed with zlib (Compression 8, Adobe Deflate) after the
  horizontal predictor (Predictor 2), 8 or 16 bits per sample, RGBA with
  ExtraSamples = 2 (unassociated alpha), ImageDescription (JSON metadata) and Software.

:func:`png_text` and :func:`tiff_text` read those text fields back (from any PNG or
TIFF, not only these) without decoding the pixels.
"""

from __future__ import annotations

import struct
import zlib
from typing import BinaryIO

import numpy as np

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
TIFF_LE, TIFF_BE = b"II*\x00", b"MM\x00*"
#: Rows per TIFF strip (and per zlib block of a PNG).
TIFF_ROWS = 16
_PNG_BLOCK_ROWS = 64
#: The compression level of both (zlib's default).
LEVEL = 6


def _check(image: np.ndarray) -> tuple[int, int, int, int]:
    """(h, w, c, bits) of an (h, w, 3|4) uint8 or uint16 image; ValueError otherwise."""
    if image.ndim != 3 or image.shape[-1] not in (3, 4) or image.dtype not in (np.uint8,
                                                                              np.uint16):
        raise ValueError(f"an image to encode is an (h, w, 3) or (h, w, 4) uint8 or uint16 "
                         f"array, not {image.shape} {image.dtype}")
    h, w, c = image.shape
    return h, w, c, 8 * image.dtype.itemsize


# -- PNG -----------------------------------------------------------------------------------
def _chunk(kind: bytes, data: bytes) -> bytes:
    return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))


def write_png(image: np.ndarray, fh: BinaryIO, text: dict[str, str] | None = None) -> None:
    """Write an (h, w, 3|4) uint8 or uint16 ``image`` as an RGB or RGBA PNG of its bit
    depth to ``fh``.

    text : {keyword: text}; ASCII texts go in tEXt chunks, others in iTXt (UTF-8).
    """
    image = np.asarray(image)
    h, w, c, bits = _check(image)
    fh.write(PNG_SIGNATURE)
    fh.write(_chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, bits, 2 if c == 3 else 6, 0, 0, 0)))
    for key, value in (text or {}).items():
        keyword = key.encode("latin-1")
        if value.isascii():
            fh.write(_chunk(b"tEXt", keyword + b"\0" + value.encode("ascii")))
        else:
            fh.write(_chunk(b"iTXt", keyword + b"\0\0\0\0\0" + value.encode("utf-8")))
    bpp = c * bits // 8                                 # bytes per pixel
    big = image.dtype.newbyteorder(">")
    deflate = zlib.compressobj(LEVEL)
    for r0 in range(0, h, _PNG_BLOCK_ROWS):
        raw = np.ascontiguousarray(image[r0:r0 + _PNG_BLOCK_ROWS], dtype=big)
        raw = raw.view(np.uint8).reshape(len(raw), w * bpp)
        rows = np.empty((len(raw), 1 + w * bpp), np.uint8)
        rows[:, 0] = 1                                  # filter type 1 (Sub)
        rows[:, 1:1 + bpp] = raw[:, :bpp]
        np.subtract(raw[:, bpp:], raw[:, :-bpp], out=rows[:, 1 + bpp:])   # mod 256
        data = deflate.compress(rows.tobytes())
        if data:
            fh.write(_chunk(b"IDAT", data))
    fh.write(_chunk(b"IDAT", deflate.flush()))
    fh.write(_chunk(b"IEND", b""))


def png_text(fh: BinaryIO) -> dict[str, str]:
    """{keyword: text} of the tEXt, zTXt and iTXt chunks before the image data of the PNG
    open in ``fh`` (positioned at its start); ValueError if it is not a PNG."""
    if fh.read(8) != PNG_SIGNATURE:
        raise ValueError("not a PNG file")
    out = {}
    while True:
        head = fh.read(8)
        if len(head) < 8:
            return out
        length, kind = struct.unpack(">I4s", head)
        if kind in (b"IDAT", b"IEND"):
            return out
        if kind not in (b"tEXt", b"zTXt", b"iTXt"):
            fh.seek(length + 4, 1)
            continue
        data = fh.read(length)
        fh.seek(4, 1)                                   # CRC
        key, _, rest = data.partition(b"\0")
        if kind == b"tEXt":
            value = rest.decode("latin-1")
        elif kind == b"zTXt":
            value = zlib.decompress(rest[1:]).decode("latin-1")
        else:
            compressed, rest = rest[0], rest[2:]
            _, _, rest = rest.partition(b"\0")          # language tag
            _, _, rest = rest.partition(b"\0")          # translated keyword
            value = (zlib.decompress(rest) if compressed else rest).decode("utf-8")
        out[key.decode("latin-1")] = value


# -- TIFF ----------------------------------------------------------------------------------
_SHORT, _LONG, _ASCII = 3, 4, 2


def write_tiff(image: np.ndarray, fh: BinaryIO, description: str | None = None,
               software: str | None = None) -> None:
    """Write an (h, w, 3|4) uint8 or uint16 ``image`` as a deflate-compressed RGB or RGBA
    TIFF of its bit depth to ``fh`` (little-endian; module docstring).

    description, software : ASCII texts for the ImageDescription and Software tags.
    """
    image = np.asarray(image)
    h, w, c, bits = _check(image)
    little = image.astype(image.dtype.newbyteorder("<"), copy=False)
    strips = []
    for r0 in range(0, h, TIFF_ROWS):
        block = np.array(little[r0:r0 + TIFF_ROWS])
        block[:, 1:] -= little[r0:r0 + TIFF_ROWS, :-1]  # Predictor 2, wrapping
        strips.append(zlib.compress(block.tobytes(), LEVEL))
    out = bytearray(b"II*\x00\0\0\0\0")
    offsets = []
    for strip in strips:
        offsets.append(len(out))
        out += strip
        if len(out) % 2:
            out += b"\0"                                # values start on a word boundary
    entries = [(256, _LONG, [w]), (257, _LONG, [h]), (258, _SHORT, [bits] * c),
               (259, _SHORT, [8]), (262, _SHORT, [2])]
    if description is not None:
        entries.append((270, _ASCII, description))
    entries += [(273, _LONG, offsets), (277, _SHORT, [c]), (278, _LONG, [TIFF_ROWS]),
                (279, _LONG, [len(s) for s in strips]), (284, _SHORT, [1])]
    if software is not None:
        entries.append((305, _ASCII, software))
    entries.append((317, _SHORT, [2]))
    if c == 4:
        entries.append((338, _SHORT, [2]))
    entries.append((339, _SHORT, [1] * c))
    ifd = len(out)
    struct.pack_into("<I", out, 4, ifd)
    extra = ifd + 2 + 12 * len(entries) + 4            # where out-of-line values go
    table, values = bytearray(struct.pack("<H", len(entries))), bytearray()
    for tag, kind, value in entries:
        if kind == _ASCII:
            data = value.encode("ascii") + b"\0"
            count = len(data)
        else:
            data = struct.pack(f"<{len(value)}{'H' if kind == _SHORT else 'I'}", *value)
            count = len(value)
        if len(data) <= 4:
            table += struct.pack("<HHI", tag, kind, count) + data.ljust(4, b"\0")
        else:
            table += struct.pack("<HHII", tag, kind, count, extra + len(values))
            values += data + (b"\0" if len(data) % 2 else b"")
    fh.write(bytes(out) + bytes(table) + b"\0\0\0\0" + bytes(values))


def tiff_text(fh: BinaryIO) -> dict[int, str]:
    """{tag: text} of the ASCII tags of the first IFD of the TIFF open in ``fh``
    (positioned at its start); ValueError if it is not a TIFF."""
    head = fh.read(8)
    if head[:4] not in (TIFF_LE, TIFF_BE):
        raise ValueError("not a TIFF file")
    order = "<" if head[:2] == b"II" else ">"
    (ifd,) = struct.unpack(order + "I", head[4:])
    fh.seek(ifd)
    (count,) = struct.unpack(order + "H", fh.read(2))
    table = fh.read(12 * count)
    out = {}
    for i in range(count):
        tag, kind, n = struct.unpack(order + "HHI", table[12 * i:12 * i + 8])
        if kind != _ASCII:
            continue
        raw = table[12 * i + 8:12 * i + 12]
        if n > 4:
            fh.seek(struct.unpack(order + "I", raw)[0])
            raw = fh.read(n)
        out[tag] = raw[:n].split(b"\0", 1)[0].decode("ascii", "replace")
    return out
