"""Texture images: loading (ImageTexture through pillow, PixelTexture), mip maps,
and filtered lookups.

An image is stored as (h, w, c) float64 in [0, 1] with row 0 at t = 0 (the
bottom of the picture, as X3D texture coordinates run), c = 1 (intensity),
2 (intensity + alpha), 3 (RGB) or 4 (RGBA).  Lookups are bilinear between
texels and linear between mip levels (trilinear): the level comes from the
hit's footprint in texels, taken from ray differentials by the caller, so a
texture seen from afar is averaged instead of aliased (the moiré scene).

A second filter, ``"xite"`` (``RenderOptions(texture_filter="xite")``,
``--texture-filter xite``), reproduces what X_ITE 15 shows
in Chromium with its default TextureQuality MEDIUM (minificationFilter
NEAREST_PIXEL_AVG_MIPMAP = GL ``NEAREST_MIPMAP_LINEAR``, magnification
``LINEAR``) on the SwiftShader GPU its reference renders were made with: mip
levels that are point-decimated (each texel of level k+1 is one texel of level
k, not the mean of four), the nearest texel in each of the two levels around
the level of detail λ, linear between them, and bilinear on level 0 where
λ ≤ 0.  It is for comparing with those renders: it aliases (the moiré plane's
far end shows whole stripes), so it is not the default.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import os
from pathlib import Path

import numpy as np

from x3dtrace.model import memory
from x3dtrace.model.errors import X3DError, warn
from x3dtrace.model.urls import FileRead, is_file, resolve_local
from x3dtrace.textures.image import MAX_TEXELS, check_image_size, read_image

#: The image shown where a texture cannot be read: a magenta/black checker of
#: 4×4-texel squares (so bilinear filtering leaves pure magenta inside them).
_MISSING = np.kron(np.array([[1, 0], [0, 1]], float), np.ones((4, 4)))[:, :, None] * [1, 0, 1]

#: Texture filters: "trilinear" (the default) and "xite" (see the module docstring).
FILTERS = ("trilinear", "xite")

#: Channels counted for an image file before it is decoded: its header is read without
#: its mode, so the most a decoded image has (RGBA); an RGB file takes ¾ of it.
FILE_CHANNELS = 4


def pyramid_shapes(height: int, width: int) -> list[tuple[int, int]]:
    """[(h_k, w_k)] of a mip pyramid: level 0, then each side halved (floor, as
    :func:`_halve` does) while it is above 1, down to 1×1."""
    shapes = [(height, width)]
    while height > 1 or width > 1:
        height, width = max(1, height // 2), max(1, width // 2)
        shapes.append((height, width))
    return shapes


def texture_bytes(width: int, height: int, channels: int = FILE_CHANNELS) -> int:
    """Bytes the :class:`Texture` of a ``width`` × ``height`` image of ``channels``
    channels takes, mip levels included (float64; about 4/3 of level 0 for a square,
    up to twice it for a long strip)."""
    return 8 * channels * sum(h * w for h, w in pyramid_shapes(height, width))


def decode_bytes(width: int, height: int, channels: int = FILE_CHANNELS) -> int:
    """Bytes decoding such an image into a :class:`Texture` takes at its peak: the image as
    float64 and the pyramid it is copied into (:meth:`Texture.from_array`).  What the
    memory budget counts before a texture is decoded (:mod:`x3dtrace.model.memory`);
    afterwards the texture's own :attr:`Texture.nbytes`."""
    return 8 * channels * width * height + texture_bytes(width, height, channels)


@dataclasses.dataclass(frozen=True, eq=False)
class Texture:
    """A texture with its mip pyramid.

    levels : list of (h_k, w_k, c) float64 arrays, level 0 full size, each
        level half the previous (box filter), down to 1×1
    repeat_s, repeat_t : wrap (True) or clamp (False)
    data : (n,) float64, the levels one after the other, of which ``levels`` are views
        (:meth:`from_array` makes it; the compiled lookup reads it as it is: :attr:`packed`)
    """

    levels: tuple
    repeat_s: bool = True
    repeat_t: bool = True
    label: str = ""
    data: np.ndarray | None = dataclasses.field(default=None, repr=False)

    @property
    def channels(self) -> int:
        return int(self.levels[0].shape[2])

    @property
    def has_alpha(self) -> bool:
        return self.channels in (2, 4)

    @property
    def nbytes(self) -> int:
        """Bytes of the mip pyramid (the levels' arrays)."""
        return sum(level.nbytes for level in self.levels)

    @staticmethod
    def from_array(image: np.ndarray, repeat_s=True, repeat_t=True, label="") -> "Texture":
        """image : (h, w, c) float64 in [0, 1], row 0 at t = 0.

        The pyramid is one flat buffer (:attr:`data`), each level a view of it, so the
        compiled lookup's packed form is that buffer, not a second copy."""
        image = np.asarray(image, dtype=np.float64)
        h, w, c = image.shape
        shapes = pyramid_shapes(h, w)
        data = np.empty(c * sum(a * b for a, b in shapes))
        levels, offset = [], 0
        for a, b in shapes:
            level = data[offset:offset + a * b * c].reshape(a, b, c)
            level[...] = _halve(levels[-1]) if levels else image
            levels.append(level)
            offset += a * b * c
        data.flags.writeable = False
        for level in levels:
            level.flags.writeable = False
        return Texture(tuple(levels), bool(repeat_s), bool(repeat_t), label, data)

    @functools.cached_property
    def packed(self) -> tuple:
        """The pyramid as one flat array for the compiled lookup: (data, offsets, heights,
        widths) as :func:`x3dtrace.textures.kernels.pack_levels` makes them; :attr:`data`
        itself when the texture has it (built on first use otherwise)."""
        from x3dtrace.textures.kernels import pack_levels
        if self.data is None:
            return pack_levels(self.levels)
        sizes = np.array([level.size for level in self.levels], np.int64)
        offsets = np.concatenate([[0], np.cumsum(sizes)[:-1]]).astype(np.int64)
        return (self.data, offsets, np.array([lv.shape[0] for lv in self.levels], np.int64),
                np.array([lv.shape[1] for lv in self.levels], np.int64))

    def sample(self, st: np.ndarray, footprint: np.ndarray | None = None,
               filter: str = "trilinear", compiled: bool = False) -> np.ndarray:
        """(k, c) float64 filtered values at texture coordinates ``st`` (k, 2).

        footprint : (k,) size of the hit's pixel in texture-coordinate units
            (None: the finest level, plain bilinear)
        filter : one of :data:`FILTERS` (module docstring)
        compiled : use :mod:`x3dtrace.textures.kernels` (the same values) for "trilinear"
        """
        if compiled and filter == "trilinear":
            from x3dtrace.textures.kernels import trilinear
            return trilinear(self.packed, self.channels, st, footprint, self.repeat_s,
                             self.repeat_t)
        if footprint is None:
            return _bilinear(self.levels[0], st, self.repeat_s, self.repeat_t)
        h, w = self.levels[0].shape[:2]
        texels = np.maximum(footprint * max(h, w), 1e-12)
        if filter == "xite":
            return self._sample_xite(st, np.log2(texels))
        lod = np.clip(np.log2(texels), 0.0, len(self.levels) - 1)
        low = np.floor(lod).astype(np.int64)
        frac = (lod - low)[:, None]
        out = np.empty((len(st), self.channels))
        for level in np.unique(low):
            sel = low == level
            a = _bilinear(self.levels[level], st[sel], self.repeat_s, self.repeat_t)
            if level + 1 < len(self.levels):
                b = _bilinear(self.levels[level + 1], st[sel], self.repeat_s, self.repeat_t)
                a = a + frac[sel] * (b - a)
            out[sel] = a
        return out

    @functools.cached_property
    def decimated_levels(self) -> tuple:
        """The mip pyramid as X_ITE's reference renders have it: level k+1 takes one
        texel of level k per texel, not a mean (built on first use)."""
        levels = [self.levels[0]]
        while levels[-1].shape[0] > 1 or levels[-1].shape[1] > 1:
            levels.append(_decimate(levels[-1]))
            levels[-1].flags.writeable = False
        return tuple(levels)

    def _sample_xite(self, st: np.ndarray, lam: np.ndarray) -> np.ndarray:
        """GL NEAREST_MIPMAP_LINEAR on :attr:`decimated_levels`, LINEAR where λ ≤ 0."""
        levels = self.decimated_levels
        out = np.empty((len(st), self.channels))
        mag = lam <= 0.0
        if mag.any():
            out[mag] = _bilinear(levels[0], st[mag], self.repeat_s, self.repeat_t)
        lod = np.minimum(lam[~mag], len(levels) - 1)
        low = np.floor(lod).astype(np.int64)
        frac = (lod - low)[:, None]
        sub = st[~mag]
        res = np.empty((len(sub), self.channels))
        for level in np.unique(low):
            sel = low == level
            a = _nearest(levels[level], sub[sel], self.repeat_s, self.repeat_t)
            if level + 1 < len(levels):
                b = _nearest(levels[level + 1], sub[sel], self.repeat_s, self.repeat_t)
                a = a + frac[sel] * (b - a)
            res[sel] = a
        out[~mag] = res
        return out


def _decimate(image: np.ndarray) -> np.ndarray:
    """Half-size (floor) level by point sampling, as measured on X_ITE's renders.

    Each destination texel takes the source texel under its centre, rounding up
    at the tie, in the image's top-row-first order: on even sides, column 2i+1
    and (rows counted from the bottom, as stored here) row 2j.  (Fitting
    X_ITE's pixels of the texturas scene to level-0 texels leaves under 1.2
    levels of residual with this rule; a 2×2 mean leaves far more.)
    """
    h, w = image.shape[:2]
    if h > 1:
        h1 = h // 2
        top_first = np.floor((np.arange(h1) + 0.5) * h / h1).astype(np.int64)
        image = image[(h - 1 - top_first)[::-1]]
    if w > 1:
        w1 = w // 2
        image = image[:, np.floor((np.arange(w1) + 0.5) * w / w1).astype(np.int64)]
    return np.ascontiguousarray(image)


def _nearest(image: np.ndarray, st: np.ndarray, repeat_s: bool, repeat_t: bool) -> np.ndarray:
    """Nearest-texel lookup (GL NEAREST): texel floor(s·w); wrap or clamp per axis."""
    h, w = image.shape[:2]
    x = np.floor(st[:, 0] * w).astype(np.int64)
    y = np.floor(st[:, 1] * h).astype(np.int64)
    return image[_wrap(y, h, repeat_t), _wrap(x, w, repeat_s)]


def _halve(image: np.ndarray) -> np.ndarray:
    """Box-filter a (h, w, c) image to half size (odd sides keep their last row)."""
    h, w = image.shape[:2]
    if h > 1:
        even = image[: h - h % 2]
        image = 0.5 * (even[0::2] + even[1::2])
    if w > 1:
        even = image[:, : w - w % 2]
        image = 0.5 * (even[:, 0::2] + even[:, 1::2])
    return np.ascontiguousarray(image)


def _wrap(x: np.ndarray, n: int, repeat: bool) -> np.ndarray:
    return np.mod(x, n) if repeat else np.clip(x, 0, n - 1)


def _bilinear(image: np.ndarray, st: np.ndarray, repeat_s: bool, repeat_t: bool) -> np.ndarray:
    """Bilinear lookup: texel centres at (i + ½)/w; wrap or clamp per axis."""
    h, w = image.shape[:2]
    s = st[:, 0] if repeat_s else np.clip(st[:, 0], 0.0, 1.0)
    t = st[:, 1] if repeat_t else np.clip(st[:, 1], 0.0, 1.0)
    x = s * w - 0.5
    y = t * h - 0.5
    x0 = np.floor(x)
    y0 = np.floor(y)
    fx = (x - x0)[:, None]
    fy = (y - y0)[:, None]
    x0 = x0.astype(np.int64)
    y0 = y0.astype(np.int64)
    xa, xb = _wrap(x0, w, repeat_s), _wrap(x0 + 1, w, repeat_s)
    ya, yb = _wrap(y0, h, repeat_t), _wrap(y0 + 1, h, repeat_t)
    top = image[ya, xa] * (1 - fx) + image[ya, xb] * fx
    bottom = image[yb, xa] * (1 - fx) + image[yb, xb] * fx
    return top * (1 - fy) + bottom * fy


# -- loading ----------------------------------------------------------------------------
def missing_texture(repeat_s=True, repeat_t=True, label="missing") -> Texture:
    """The visible fallback for a texture that could not be read."""
    return Texture.from_array(_MISSING, repeat_s, repeat_t, label)


def pixel_texture_image(image, loc=None, label=None) -> np.ndarray:
    """SFImage ``(w, h, c, pixels)`` → (h, w, c) float64; the first pixel is bottom-left.

    Its size is charged to the active memory budget (:func:`decode_bytes`, mip levels
    included) before the array is made; ``loc``, ``label`` name the PixelTexture in the
    error."""
    w, h, c, pixels = image
    if w == 0 or h == 0 or c == 0:
        return np.zeros((0, 0, max(c, 1)))
    memory.charge(("PixelTexture", id(pixels)), decode_bytes(w, h, c),
                  f"PixelTexture image {w}x{h}×{c}", loc, label, "image")
    shifts = 8 * np.arange(c - 1, -1, -1)
    channels = (np.asarray(pixels, np.int64)[:, None] >> shifts[None, :]) & 0xFF
    return channels.reshape(h, w, c).astype(np.float64) / 255.0


def resolve_texture(urls, base: Path, roots, loc, label, field: str = "url",
                    report=warn) -> FileRead | None:
    """The first of ``urls`` that is a local file under one of ``roots``, as a
    :class:`~x3dtrace.model.urls.FileRead` (the file and the URL that named it), else
    None with a warning; the URL rules are :mod:`x3dtrace.model.urls`'.  The one way
    texture URLs become files: rendering and :meth:`x3dtrace.scene.Scene.files` use it.

    report : called as :func:`~x3dtrace.model.errors.warn` is (a no-op: resolve quietly)
    """
    resolved_roots = [Path(root).resolve() for root in roots]
    tried = []
    for url in urls:
        target = resolve_local(url, base, resolved_roots, loc, label, report)
        if target is None:
            continue
        if is_file(target, url, loc, label, report):
            return FileRead(target, url, base, loc, label, field)
        tried.append(url)
    report(f"texture not found (tried {', '.join(map(repr, tried)) or 'nothing'}); "
           "shown as a magenta checker", loc, label, field)
    return None


def resolve_texture_url(urls, base: Path, roots, loc, label, field: str = "url") -> Path | None:
    """The file of :func:`resolve_texture` (None: not found, warned)."""
    read = resolve_texture(urls, base, roots, loc, label, field)
    return None if read is None else read.path


class TextureCache:
    """Loaded textures keyed by (resolved path, modification time, size, repeat flags).

    It also records every file it has read (image textures, panorama images, movies):
    :meth:`files`.  A file is recorded when a frame first needs it.

    Each texture a frame asks for is charged to the active memory budget
    (:mod:`x3dtrace.model.memory`): a new one from its file's header before it is decoded
    (:func:`decode_bytes`), then, as a cached one is, at its size; over the budget is an
    X3DError naming the file and the node.  Of a movie, the cache keeps the last
    :data:`MOVIE_FRAMES` frames decoded (an animation shows each frame once or twice).
    """

    #: Decoded frames kept per movie file.
    MOVIE_FRAMES = 2

    def __init__(self):
        self._entries: dict = {}
        self._files: set[Path] = set()
        self._movie_frames: dict = {}        # movie file key → its frame keys, oldest first

    def files(self) -> frozenset:
        """The resolved paths of every file this cache has read so far."""
        return frozenset(self._files)

    def movie_texture(self, path: Path | None, node_values: dict, time: float, repeat_s,
                      repeat_t, loc, label) -> Texture | None:
        """The frame of a MovieTexture shown at scene ``time`` (:mod:`x3dtrace.textures.movies`);
        a magenta checker if the file cannot be read, None without imageio-ffmpeg."""
        from x3dtrace.textures import movies

        if not movies.available():
            warn("MovieTexture needs the video extra (pip install 'x3dtrace[video]'); "
                 "the shape is drawn untextured", loc, label, "url")
            return None
        if path is None:
            return missing_texture(repeat_s, repeat_t)
        stat = os.stat(path)
        self._files.add(path)
        file_key = (str(path), stat.st_mtime_ns, stat.st_size)
        try:
            movie = self._entries.get(("movie",) + file_key)
            if movie is None:
                movie = self._entries[("movie",) + file_key] = movies.info(path, loc, label)
            index = movies.frame_index(movie, time, **node_values)
        except X3DError as exc:
            warn(f"{exc.reason}; shown as a magenta checker", loc, label, "url")
            return missing_texture(repeat_s, repeat_t)
        key = ("frame",) + file_key + (index, repeat_s, repeat_t)
        texture = self._entries.get(key)
        w, h = movie.size
        memory.charge(("texture",) + key[1:], texture.nbytes if texture is not None
                      else decode_bytes(w, h, 3), f"MovieTexture {path.name} frame {index} "
                      f"({w}x{h})", loc, label, "url")
        if texture is None:
            try:
                texture = Texture.from_array(movies.read_frame(path, movie, index, loc, label),
                                             repeat_s, repeat_t, f"{path.name}#{index}")
            except X3DError as exc:
                warn(f"{exc.reason}; shown as a magenta checker", loc, label, "url")
                return missing_texture(repeat_s, repeat_t)
            self._entries[key] = texture
            memory.charge(("texture",) + key[1:], texture.nbytes, f"MovieTexture {path.name}",
                          loc, label, "url")
            kept = self._movie_frames.setdefault(file_key, [])
            kept.append(key)
            while len(kept) > self.MOVIE_FRAMES:
                self._entries.pop(kept.pop(0), None)
        return texture

    def image_texture(self, path: Path | None, repeat_s, repeat_t, loc, label) -> Texture:
        if path is None:
            return missing_texture(repeat_s, repeat_t)
        stat = os.stat(path)
        self._files.add(path)
        key = (str(path), stat.st_mtime_ns, stat.st_size, repeat_s, repeat_t)
        texture = self._entries.get(key)
        if texture is None:
            texture = self._entries[key] = self._decode(path, key, repeat_s, repeat_t, loc,
                                                        label)
        memory.charge(("texture",) + key, texture.nbytes, f"texture {path.name}", loc, label,
                      "url")
        return texture

    @staticmethod
    def _decode(path: Path, key, repeat_s, repeat_t, loc, label) -> Texture:
        """The texture of an image file, a magenta checker (warned) if it cannot be read.
        Its size is charged to the memory budget from the file's header before a pixel is
        decoded: over the budget is an X3DError, not a checker."""
        try:
            header = check_image_size(path, MAX_TEXELS, "texture", loc, label, "url")
        except X3DError as exc:
            warn(f"{exc.reason}; shown as a magenta checker", loc, label, "url")
            return missing_texture(repeat_s, repeat_t)
        memory.charge(("texture",) + key, decode_bytes(header.width, header.height),
                      f"texture {path.name} ({header.width}x{header.height})", loc, label, "url")
        try:
            image = read_image(path, loc, label)
        except X3DError as exc:
            warn(f"{exc.reason}; shown as a magenta checker", loc, label, "url")
            return missing_texture(repeat_s, repeat_t)
        if image.size == 0:
            return missing_texture(repeat_s, repeat_t)
        return Texture.from_array(image, repeat_s, repeat_t, path.name)


def texture_matrix(center, rotation: float, scale, translation) -> np.ndarray:
    """TextureTransform as a (3, 3) matrix on (s, t, 1): Tc' = −C·S·R·C·T·Tc (X3D 18.4.8)."""
    def translate(x, y):
        return np.array([[1.0, 0, x], [0, 1.0, y], [0, 0, 1.0]])
    c, s = math.cos(rotation), math.sin(rotation)
    rot = np.array([[c, -s, 0.0], [s, c, 0.0], [0, 0, 1.0]])
    sca = np.diag([float(scale[0]), float(scale[1]), 1.0])
    return (translate(-center[0], -center[1]) @ sca @ rot @ translate(center[0], center[1])
            @ translate(translation[0], translation[1]))
