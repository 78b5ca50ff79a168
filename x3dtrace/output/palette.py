"""One palette for a whole GIF, and its frames dithered to it.

GIF holds at most 256 colours per frame.  Pillow left alone makes a palette per frame
with its median cut and maps each pixel to the nearest entry: on the demo scene the
first frame kept 248 of its 12,030 colours, smooth shading turned into bands and a
palette that changes from frame to frame makes colours flicker.  Here:

1. **Samples** of every frame (at most :data:`SAMPLE_FRAMES` frames, evenly spaced,
   and at most :data:`SAMPLE_PIXELS` pixels in all, drawn with a fixed seed so the
   file is the same bytes on every run) are counted by colour.
2. If they hold at most 256 colours, those are the palette, exactly.  Otherwise
   pillow's fast octree gives 256 starting colours and :data:`LLOYD_ROUNDS` rounds of
   k-means (Lloyd's algorithm, each sample colour weighted by its count, distances
   computed elementwise so that no BLAS summation order can change the result) move
   them to the means of the colours they serve.
3. Every frame is mapped to that palette with Floyd–Steinberg error diffusion (pillow's),
   so a gradient between two entries becomes a mix of both rather than a band; a frame
   whose colours are all in the palette is mapped exactly instead.

Measured on scenes/demo.x3d (``animate --frames 24 --fps 12`` to .gif and to a PNG
pattern at the same size; mean absolute difference per channel of each GIF frame
against its PNG frame, in 8-bit levels), pillow's default → this:

============ ============= ======================== =========================
size         mean          after a 3×3 box blur     largest single difference
                           (what the eye averages)
============ ============= ======================== =========================
320×240      1.85 → 1.70   1.50 → 0.64              85 → 97
640×480      1.82 → 1.76   1.60 → 0.60              94 → 119 (33 pixels > 80)
============ ============= ======================== =========================

The largest differences are single pixels of the dither pattern; the bands are gone.
A sequence with at most 256 colours (scenes/spline.x3d) is kept exactly (0.0).
"""

from __future__ import annotations

import numpy as np
from PIL import Image

#: Frames sampled for the palette (evenly spaced over the sequence).
SAMPLE_FRAMES = 32
#: Pixels sampled in all (fewer when the frames have fewer).
SAMPLE_PIXELS = 1 << 21
#: Rounds of k-means after the octree's palette.
LLOYD_ROUNDS = 4
#: Distinct colours k-means works on at most (beyond, colours are pooled in bins of
#: 2 or 4 levels per channel, by their mean).
MAX_POINTS = 1 << 16
_CHUNK = 4096


def _samples(frames: list[np.ndarray]) -> np.ndarray:
    """(n, 3) uint8 colours sampled from the (h, w, 3) uint8 ``frames`` (step 1)."""
    picks = np.unique(np.linspace(0, len(frames) - 1, min(len(frames), SAMPLE_FRAMES))
                      .round().astype(int))
    per_frame = max(1, SAMPLE_PIXELS // len(picks))
    rng = np.random.default_rng(0)
    out = []
    for k in picks:
        flat = np.asarray(frames[k])[..., :3].reshape(-1, 3)
        if len(flat) > per_frame:
            flat = flat[rng.integers(0, len(flat), per_frame)]
        out.append(flat)
    return np.concatenate(out)


def _counted(samples: np.ndarray, shift: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """(distinct colours as (m, 3) float64, their counts) of (n, 3) uint8 ``samples``;
    shift > 0 pools colours whose top 8 − shift bits agree, at their mean."""
    s = samples.astype(np.int64)
    key = ((s[:, 0] >> shift) << 16) | ((s[:, 1] >> shift) << 8) | (s[:, 2] >> shift)
    keys, inverse, counts = np.unique(key, return_inverse=True, return_counts=True)
    if shift == 0:
        colours = np.stack([keys >> 16, (keys >> 8) & 255, keys & 255], axis=1)
        return colours.astype(np.float64), counts.astype(np.float64)
    inverse = inverse.reshape(-1)
    means = np.stack([np.bincount(inverse, weights=s[:, ch], minlength=len(keys))
                      for ch in range(3)], axis=1) / counts[:, None]
    return means, counts.astype(np.float64)


def _nearest(points: np.ndarray, palette: np.ndarray) -> np.ndarray:
    """(m,) index of the nearest ``palette`` entry of each point (squared distance, ties to
    the lower index), computed elementwise in chunks."""
    out = np.empty(len(points), np.int64)
    for i in range(0, len(points), _CHUNK):
        diff = points[i:i + _CHUNK, None, :] - palette[None, :, :]
        out[i:i + _CHUNK] = np.einsum("mpc,mpc->mp", diff, diff).argmin(axis=1)
    return out


def gif_palette(frames: list[np.ndarray], colors: int = 256) -> np.ndarray:
    """(n ≤ colors, 3) uint8: one palette for every (h, w, 3) uint8 frame (module
    docstring); exactly the frames' colours when the samples have at most ``colors``."""
    samples = _samples(frames)
    points, weights = _counted(samples)
    if len(points) <= colors:
        return points.astype(np.uint8)
    octree = Image.fromarray(samples.reshape(-1, 1, 3)).quantize(
        colors=colors, method=Image.Quantize.FASTOCTREE, dither=Image.Dither.NONE)
    entries = np.array(octree.getpalette(), np.float64).reshape(-1, 3)
    palette = entries[np.unique(np.asarray(octree))]          # the entries it used
    for shift in (1, 2, 3):
        if len(points) <= MAX_POINTS:
            break
        points, weights = _counted(samples, shift)
    for _ in range(LLOYD_ROUNDS):
        nearest = _nearest(points, palette)
        total = np.bincount(nearest, weights=weights, minlength=len(palette))
        for ch in range(3):
            sums = np.bincount(nearest, weights=weights * points[:, ch], minlength=len(palette))
            palette[:, ch] = np.where(total > 0, sums / np.where(total > 0, total, 1.0),
                                      palette[:, ch])
    return np.clip(np.rint(palette), 0, 255).astype(np.uint8)


def palette_image(palette: np.ndarray) -> Image.Image:
    """A pillow "P" image holding ``palette`` ((n, 3) uint8), for ``quantize(palette=…)``;
    entries past n repeat the first, so they never are a nearer colour."""
    full = np.empty((256, 3), np.uint8)
    full[:] = palette[0]
    full[:len(palette)] = palette
    image = Image.new("P", (1, 1))
    image.putpalette(full.reshape(-1).tolist())
    return image


def _keys(colours: np.ndarray) -> np.ndarray:
    c = colours.astype(np.int64)
    return (c[..., 0] << 16) | (c[..., 1] << 8) | c[..., 2]


def _exact(frame: np.ndarray, keys: np.ndarray) -> np.ndarray | None:
    """(h, w) uint8 palette indices of ``frame`` when every colour of it is in the
    palette whose sorted colour keys are ``keys``; else None."""
    key = _keys(frame)
    pos = np.minimum(np.searchsorted(keys, key), len(keys) - 1)
    return pos.astype(np.uint8) if np.array_equal(keys[pos], key) else None


def gif_frames(frames: list[np.ndarray]) -> list[Image.Image]:
    """The (h, w, 3) uint8 ``frames`` as pillow "P" images on one shared palette
    (:func:`gif_palette`), Floyd–Steinberg dithered.  A frame whose colours are all in
    the palette is mapped to it exactly (pillow's own look-up works at a lower
    precision, which costs an exact palette up to 3 levels)."""
    frames = [np.ascontiguousarray(np.asarray(f)[..., :3]) for f in frames]
    colours = gif_palette(frames)
    shared = palette_image(colours)
    keys = _keys(colours)
    exact = len(colours) <= 256 and bool(np.all(np.diff(keys) > 0))   # gif_palette's own
    out = []
    for frame in frames:
        indices = _exact(frame, keys) if exact else None
        if indices is None:
            out.append(Image.fromarray(frame, "RGB").quantize(
                palette=shared, dither=Image.Dither.FLOYDSTEINBERG))
        else:
            image = Image.fromarray(indices, "P")
            image.putpalette(shared.getpalette())
            out.append(image)
    return out
