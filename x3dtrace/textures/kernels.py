"""Compiled texture lookups (:mod:`x3dtrace.kernel`): the pixel footprint and the trilinear filter.

The readable versions are :func:`x3dtrace.shading.surface.footprint` and
:meth:`x3dtrace.textures.texture.Texture.sample`; these compute the same values one hit
at a time, without numpy's (m, …) temporaries, for the compiled render path
(``RenderOptions.kernel == "compiled"``).  ``tests/unit/textures/test_texture_kernels.py``
holds the two to 1e-12.  Kernels release the GIL.
"""

from __future__ import annotations

import math

import numpy as np

from x3dtrace.kernel import helper, kernel


def pack_levels(levels) -> tuple:
    """A mip pyramid as one flat float64 array: (data, offsets, heights, widths)."""
    data = np.ascontiguousarray(np.concatenate([lv.ravel() for lv in levels]))
    sizes = np.array([lv.size for lv in levels], np.int64)
    offsets = np.concatenate([[0], np.cumsum(sizes)[:-1]]).astype(np.int64)
    heights = np.array([lv.shape[0] for lv in levels], np.int64)
    widths = np.array([lv.shape[1] for lv in levels], np.int64)
    return data, offsets, heights, widths


def trilinear(packed: tuple, channels: int, st: np.ndarray, footprint: np.ndarray | None,
              repeat_s: bool, repeat_t: bool) -> np.ndarray:
    """(k, channels) float64: Texture.sample's trilinear filter (footprint None: the
    finest level, bilinear)."""
    data, offsets, heights, widths = packed
    st = np.ascontiguousarray(st, dtype=np.float64)
    out = np.empty((len(st), channels))
    has = footprint is not None
    fp = np.ascontiguousarray(footprint, dtype=np.float64) if has else np.zeros(0)
    _trilinear(data, offsets, heights, widths, channels, st, fp, has, repeat_s, repeat_t, out)
    return out


@helper(inline=True)
def _wrap(x, n, repeat):  # pragma: no cover - compiled
    if repeat:
        return x % n
    return min(max(x, 0), n - 1)


@helper
def _bilinear_into(data, base, h, w, c, s, t, repeat_s, repeat_t, out, i,
                   weight, add):  # pragma: no cover - compiled
    """out[i] (= or +=) weight × bilinear lookup of one level (textures._bilinear)."""
    if not repeat_s:
        s = min(max(s, 0.0), 1.0)
    if not repeat_t:
        t = min(max(t, 0.0), 1.0)
    x = s * w - 0.5
    y = t * h - 0.5
    x0 = math.floor(x)
    y0 = math.floor(y)
    fx = x - x0
    fy = y - y0
    ix = np.int64(x0)
    iy = np.int64(y0)
    xa = _wrap(ix, w, repeat_s)
    xb = _wrap(ix + 1, w, repeat_s)
    ya = _wrap(iy, h, repeat_t)
    yb = _wrap(iy + 1, h, repeat_t)
    for k in range(c):
        p00 = data[base + (ya * w + xa) * c + k]
        p01 = data[base + (ya * w + xb) * c + k]
        p10 = data[base + (yb * w + xa) * c + k]
        p11 = data[base + (yb * w + xb) * c + k]
        top = p00 * (1 - fx) + p01 * fx
        bottom = p10 * (1 - fx) + p11 * fx
        value = top * (1 - fy) + bottom * fy
        if add:
            out[i, k] += weight * value
        else:
            out[i, k] = value


@kernel("f8[:] i8[:] i8[:] i8[:] i8 f8[:,:] f8[:] b1 b1 b1 f8[:,:]", writes="out")
def _trilinear(data, offsets, heights, widths, c, st, footprint, has_footprint, repeat_s,
               repeat_t, out):  # pragma: no cover - compiled
    levels = len(offsets)
    biggest = max(heights[0], widths[0])
    for i in range(st.shape[0]):
        s = st[i, 0]
        t = st[i, 1]
        low = 0
        frac = 0.0
        if has_footprint:
            texels = max(footprint[i] * biggest, 1e-12)
            lod = min(max(math.log2(texels), 0.0), levels - 1.0)
            low = np.int64(math.floor(lod))
            frac = lod - low
        _bilinear_into(data, offsets[low], heights[low], widths[low], c, s, t, repeat_s,
                       repeat_t, out, i, 1.0, False)
        if has_footprint and low + 1 < levels:
            # a + frac·(b − a), as Texture.sample blends the two levels
            hi = low + 1
            tmp = np.empty(c)
            for k in range(c):
                tmp[k] = out[i, k]
            _bilinear_into(data, offsets[hi], heights[hi], widths[hi], c, s, t, repeat_s,
                           repeat_t, out, i, 1.0, False)
            for k in range(c):
                b = out[i, k]
                out[i, k] = tmp[k] + frac * (b - tmp[k])


def footprint(positions, triangles, texcoords, tri, points, origins, directions,
              do_dx, do_dy, dd_dx, dd_dy) -> np.ndarray:
    """(m,) float64: :func:`x3dtrace.shading.surface.footprint`, compiled."""
    out = np.empty(len(tri))
    _footprint(positions, triangles, texcoords, np.ascontiguousarray(tri, np.int64),
               np.ascontiguousarray(points, np.float64),
               np.ascontiguousarray(origins, np.float64),
               np.ascontiguousarray(directions, np.float64),
               np.asarray(do_dx, np.float64), np.asarray(do_dy, np.float64),
               np.asarray(dd_dx, np.float64), np.asarray(dd_dy, np.float64), out)
    return out


@kernel("f8[:,:] i8[:,:] f8[:,:,:] i8[:] f8[:,:] f8[:,:] f8[:,:] f8[:] f8[:] f8[:] f8[:] f8[:]",
        writes="out")
def _footprint(positions, triangles, texcoords, tri, points, origins, directions, do_dx,
               do_dy, dd_dx, dd_dy, out):  # pragma: no cover - compiled
    e1 = np.empty(3)
    e2 = np.empty(3)
    n = np.empty(3)
    for i in range(len(tri)):
        t = tri[i]
        a0, a1, a2 = triangles[t, 0], triangles[t, 1], triangles[t, 2]
        for k in range(3):
            e1[k] = positions[a1, k] - positions[a0, k]
            e2[k] = positions[a2, k] - positions[a0, k]
        n[0] = e1[1] * e2[2] - e1[2] * e2[1]
        n[1] = e1[2] * e2[0] - e1[0] * e2[2]
        n[2] = e1[0] * e2[1] - e1[1] * e2[0]
        d1s = texcoords[t, 1, 0] - texcoords[t, 0, 0]
        d1t = texcoords[t, 1, 1] - texcoords[t, 0, 1]
        d2s = texcoords[t, 2, 0] - texcoords[t, 0, 0]
        d2t = texcoords[t, 2, 1] - texcoords[t, 0, 1]
        g11 = e1[0] * e1[0] + e1[1] * e1[1] + e1[2] * e1[2]
        g12 = e1[0] * e2[0] + e1[1] * e2[1] + e1[2] * e2[2]
        g22 = e2[0] * e2[0] + e2[1] * e2[1] + e2[2] * e2[2]
        det = g11 * g22 - g12 * g12
        safe = det if abs(det) > 0 else 1.0
        size = 0.0
        finite = True
        for axis in range(2):
            do = do_dx if axis == 0 else do_dy
            dd = dd_dx if axis == 0 else dd_dy
            ox = origins[i, 0] + do[0]
            oy = origins[i, 1] + do[1]
            oz = origins[i, 2] + do[2]
            dx = directions[i, 0] + dd[0]
            dy = directions[i, 1] + dd[1]
            dz = directions[i, 2] + dd[2]
            denom = dx * n[0] + dy * n[1] + dz * n[2]
            num = ((points[i, 0] - ox) * n[0] + (points[i, 1] - oy) * n[1]
                   + (points[i, 2] - oz) * n[2])
            t2 = num / (denom if abs(denom) > 0 else 1e-300)
            px = ox + t2 * dx - points[i, 0]
            py = oy + t2 * dy - points[i, 1]
            pz = oz + t2 * dz - points[i, 2]
            b1 = px * e1[0] + py * e1[1] + pz * e1[2]
            b2 = px * e2[0] + py * e2[1] + pz * e2[2]
            a = (g22 * b1 - g12 * b2) / safe
            b = (g11 * b2 - g12 * b1) / safe
            us = a * d1s + b * d2s
            ut = a * d1t + b * d2t
            length = math.sqrt(us * us + ut * ut)
            finite = finite and math.isfinite(length)      # numpy's maximum keeps NaN
            size = length if axis == 0 else max(size, length)
        out[i] = size if (finite and abs(det) > 0) else 0.0
