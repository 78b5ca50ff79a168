"""Image error metrics, in 8-bit levels, with coverage counted apart.

Used by ``tools/compare_refs.py`` and the tests that compare x3dtrace with
reference renders.  Images are (h, w, 3) uint8; masks are (h, w) bool.
"""

from __future__ import annotations

import dataclasses

import numpy as np


@dataclasses.dataclass(frozen=True)
class ImageErrors:
    """Errors over the pixels of ``mask``: max and mean absolute error (levels,
    over channels), the fraction of pixels whose worst channel is over
    ``tolerance``, and PSNR in dB (inf when identical)."""

    pixels: int
    max_abs: int
    mean_abs: float
    fraction_over: float
    tolerance: int
    psnr: float

    @property
    def fraction_within(self) -> float:
        return 1.0 - self.fraction_over


def image_errors(a: np.ndarray, b: np.ndarray, mask: np.ndarray | None = None,
                 tolerance: int = 2) -> ImageErrors:
    """Compare two (h, w, 3) uint8 images over ``mask`` (default: all pixels)."""
    if a.shape != b.shape:
        raise ValueError(f"image sizes differ: {a.shape} and {b.shape}")
    diff = np.abs(a.astype(np.int16) - b.astype(np.int16))
    if mask is None:
        mask = np.ones(a.shape[:2], bool)
    d = diff[mask]
    if d.size == 0:
        return ImageErrors(0, 0, 0.0, 0.0, tolerance, float("inf"))
    worst = d.max(axis=1)
    mse = float(np.mean(d.astype(np.float64) ** 2))
    psnr = float("inf") if mse == 0 else 10 * np.log10(255.0 ** 2 / mse)
    return ImageErrors(int(len(d)), int(d.max()), float(d.mean()),
                       float(np.mean(worst > tolerance)), tolerance, psnr)


def covered(image: np.ndarray, background: np.ndarray, threshold: int = 2) -> np.ndarray:
    """(h, w) bool: pixels that differ from the background image by more than
    ``threshold`` levels in some channel (how coverage is read off a reference
    render, whose renderer's own coverage is unknown)."""
    return np.abs(image.astype(np.int16) - background.astype(np.int16)).max(axis=-1) > threshold


def diff_heatmap(a: np.ndarray, b: np.ndarray, scale: float = 8.0) -> np.ndarray:
    """(h, w, 3) uint8 heat map of the worst-channel difference (×``scale``)."""
    d = np.abs(a.astype(np.int16) - b.astype(np.int16)).max(axis=-1).astype(np.float64)
    v = np.clip(d * scale / 255.0, 0.0, 1.0)
    return (np.stack([v, v ** 2, 0.25 * (1 - v) * (d > 0)], axis=-1) * 255).round().astype(np.uint8)


# -- against an analytic reference: silhouette and shading apart ------------------------
@dataclasses.dataclass(frozen=True)
class SplitErrors:
    """An image against a reference, with silhouette errors counted apart.

    coverage_mismatch : mean |coverage − reference coverage| over all pixels
        (with boolean coverage: the fraction of pixels covered by exactly one)
    coverage_pixels : the fraction of pixels whose coverage differs at all
    shading : errors over the pixels both images cover fully (and see the same
        thing, when ids are given)
    silhouette : errors over every other pixel that either image covers at all
    whole : errors over every pixel
    """

    coverage_mismatch: float
    coverage_pixels: float
    shading: ImageErrors
    silhouette: ImageErrors
    whole: ImageErrors

    def as_dict(self) -> dict:
        return dataclasses.asdict(self)


def coverage_mismatch(cover: np.ndarray, ref_cover: np.ndarray) -> float:
    """Mean |Δ coverage| of two (h, w) bool or [0, 1] coverage images: the fraction
    of the image's area that one covers and the other does not (exact for bool)."""
    a = np.asarray(cover, np.float64)
    b = np.asarray(ref_cover, np.float64)
    if a.shape != b.shape:
        raise ValueError(f"coverage sizes differ: {a.shape} and {b.shape}")
    return float(np.mean(np.abs(a - b))) if a.size else 0.0


def split_errors(ours8: np.ndarray, our_cover: np.ndarray, ref8: np.ndarray,
                 ref_cover: np.ndarray, tolerance: int = 1, our_id: np.ndarray | None = None,
                 ref_id: np.ndarray | None = None) -> SplitErrors:
    """Compare (h, w, 3) uint8 images whose (h, w) coverage (bool, or the fraction
    of samples that hit) is known, keeping silhouette errors out of the shading
    errors: ``shading`` counts only pixels that both cover fully and, when the
    (h, w) ids of what each pixel sees are given (e.g. shape indices), see the
    same thing; the others that either image touches are ``silhouette``."""
    a = np.asarray(our_cover, np.float64)
    b = np.asarray(ref_cover, np.float64)
    if a.shape != ours8.shape[:2] or b.shape != ref8.shape[:2]:
        raise ValueError(f"coverage {a.shape}, {b.shape} does not match images "
                         f"{ours8.shape}, {ref8.shape}")
    full = (a >= 1.0) & (b >= 1.0)
    if our_id is not None and ref_id is not None:
        full &= np.asarray(our_id) == np.asarray(ref_id)
    touched = (a > 0.0) | (b > 0.0)
    return SplitErrors(coverage_mismatch(a, b), float(np.mean(a != b)) if a.size else 0.0,
                       image_errors(ours8, ref8, full, tolerance),
                       image_errors(ours8, ref8, touched & ~full, tolerance),
                       image_errors(ours8, ref8, None, tolerance))


def interior(labels: np.ndarray, margin: int = 1) -> np.ndarray:
    """(h, w) bool: pixels whose label (e.g. the shape seen, −1 for background) is
    ≥ 0 and shared by every pixel within ``margin`` pixels (a square window), i.e.
    away from silhouettes and from edges between shapes."""
    labels = np.asarray(labels)
    h, w = labels.shape
    keep = labels >= 0
    padded = np.pad(labels, margin, constant_values=-1)
    for dy in range(-margin, margin + 1):
        for dx in range(-margin, margin + 1):
            keep &= padded[margin + dy:margin + dy + h, margin + dx:margin + dx + w] == labels
    return keep
