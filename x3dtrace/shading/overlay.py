"""Lines and points drawn over the traced image (IndexedLineSet, LineSet,
PointSet, Arc2D, Circle2D, Polyline2D, Polypoint2D).

They have no area, so rays cannot hit them: each segment is projected and
sampled once per pixel along its length, each point once, and a sample is
drawn as a square of its width in pixels (1 unless LineProperties or
PointProperties say otherwise) where it is nearer than the traced surface at
that pixel (the first visible hit's depth along the view axis).
They are unlit: Color per vertex, else Material.emissiveColor, else white
(X3D 11.4.10–12).  Segments are clipped to the near plane first.
"""

from __future__ import annotations

import numpy as np

from x3dtrace.frame.types import WorldLines

#: Relative depth margin: a line lying on a surface (an outline) stays visible.
DEPTH_MARGIN = 1e-6
#: Upper bound on samples per frame (bounded memory for pathological scenes).
MAX_SAMPLES = 50_000_000
#: Widest line or point drawn, in pixels.
MAX_WIDTH = 64


def _brush(px, py, d, c, widths):
    """Samples of width w > 1 pixel widened into w×w squares of samples (one per
    pixel around the centre); widths are rounded to whole pixels, 1 to MAX_WIDTH."""
    w = np.clip(np.rint(np.where(np.isfinite(widths), widths, 1.0)), 1, MAX_WIDTH).astype(
        np.int64)
    if (w == 1).all():
        return px, py, d, c
    parts = [(px[w == 1], py[w == 1], d[w == 1], c[w == 1])]
    for size in np.unique(w[w > 1]):
        sel = w == size
        offsets = np.arange(size) - (size - 1) / 2.0
        ox, oy = (o.ravel() for o in np.meshgrid(offsets, offsets))
        k = len(ox)
        parts.append(((px[sel][:, None] + ox).ravel(), (py[sel][:, None] + oy).ravel(),
                      np.repeat(d[sel], k), np.repeat(c[sel], k, axis=0)))
    return tuple(np.concatenate(x) for x in zip(*parts))


def _clip_near(a, b, ca, cb, camera, widths):
    """Clip segments a→b to depth ≥ near (drop those wholly in front of it)."""
    forward = camera.forward
    da = (a - camera.position) @ forward
    db = (b - camera.position) @ forward
    near = camera.near
    keep = (da >= near) | (db >= near)
    a, b, ca, cb, da, db = a[keep], b[keep], ca[keep], cb[keep], da[keep], db[keep]
    widths = widths[keep]
    t = np.clip((near - da) / np.where(db != da, db - da, 1.0), 0.0, 1.0)[:, None]
    on_plane, c_on_plane = a + t * (b - a), ca + t * (cb - ca)     # where depth = near
    fix_a = (da < near)[:, None]
    fix_b = (db < near)[:, None]
    a, ca = np.where(fix_a, on_plane, a), np.where(fix_a, c_on_plane, ca)
    b, cb = np.where(fix_b, on_plane, b), np.where(fix_b, c_on_plane, cb)
    return a, b, ca, cb, widths


def draw(lines: WorldLines, camera, width: int, height: int, color: np.ndarray,
         alpha: np.ndarray, depth: np.ndarray) -> None:
    """Draw ``lines`` into the image in place.

    color : (h·w, 3) float32; alpha : (h·w,) float32; depth : (h·w,) float64 traced
    depth of each pixel's first visible hit (inf where nothing was hit).
    """
    if lines.is_empty:
        return
    samples, sample_colors, sample_widths = [], [], []
    if len(lines.segments):
        a, b, ca, cb, wa = _clip_near(lines.segments[:, 0], lines.segments[:, 1],
                                      lines.segment_colors[:, 0], lines.segment_colors[:, 1],
                                      camera, lines.segment_widths)
        if len(a):
            ax, ay, _ = camera.project(a, width, height)
            bx, by, _ = camera.project(b, width, height)
            length = np.hypot(bx - ax, by - ay)
            # A sample per pixel of length; a segment longer than the image needs no more
            # than 4·(w + h) (and an unbounded one — points far off-screen — none more).
            length = np.where(np.isfinite(length), np.minimum(length, 4 * (width + height)), 0)
            count = np.ceil(length).astype(np.int64) + 1
            if count.sum() > MAX_SAMPLES:
                count = np.maximum(1, (count * MAX_SAMPLES // count.sum()))
            seg = np.repeat(np.arange(len(a)), count)
            first = np.cumsum(count) - count
            step = np.arange(len(seg)) - first[seg]
            s = (step / np.maximum(count[seg] - 1, 1))[:, None]
            # Samples are placed in world space (correct depth under perspective).
            samples.append(a[seg] + s * (b[seg] - a[seg]))
            sample_colors.append(ca[seg] + s * (cb[seg] - ca[seg]))
            sample_widths.append(wa[seg])
    if len(lines.points):
        samples.append(lines.points)
        sample_colors.append(lines.point_colors)
        sample_widths.append(lines.point_sizes)
    if not samples:
        return                          # every segment was in front of the near plane
    p = np.concatenate(samples)
    c = np.concatenate(sample_colors)
    px, py, d = camera.project(p, width, height)
    px, py, d, c = _brush(px, py, d, c, np.concatenate(sample_widths))
    inside = ((d >= camera.near) & (d <= camera.far) & (px >= 0) & (px < width) & (py >= 0)
              & (py < height))                     # False for NaN and ±inf too
    i = px[inside].astype(np.int64)
    j = py[inside].astype(np.int64)
    index = j * width + i
    d, c = d[inside], c[inside]
    visible = d <= depth[index] * (1.0 + DEPTH_MARGIN)
    index, d, c = index[visible], d[visible], c[visible]
    # Nearest sample wins per pixel: sort far to near, so the last write is nearest.
    order = np.argsort(-d, kind="stable")
    color[index[order]] = c[order]
    alpha[index[order]] = 1.0
