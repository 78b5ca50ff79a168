"""Geometry2D (X3D 19775-1 clause 14): the filled nodes as triangle meshes in z = 0.

ArcClose2D, Disk2D, Rectangle2D and TriangleSet2D become a
:class:`~x3dtrace.geometry.mesh.LocalMesh` in the z = 0 plane.  Clause 14.2.1: the front
face of every 2D face is on the positive side of z = 0, so every triangle is
counter-clockwise seen from +z and its normal is (0, 0, 1) whatever order the
file lists the points in; these nodes are ``solid FALSE`` by default (both
sides lit).  The line and point nodes (Arc2D, Circle2D, Polyline2D,
Polypoint2D, and Disk2D with innerRadius = outerRadius) are drawn as lines:
see :mod:`x3dtrace.geometry.lines`, which uses :func:`arc_points` from here.

Angles: an arc runs counter-clockwise (seen from +z) from ``startAngle`` to
``endAngle``, measured from +x; equal angles (or a difference of 2π) mean the
whole circle.  Curved outlines are polygons of :data:`DEFAULT_SEGMENTS` sides
per full turn (an arc gets its share, at least one): the silhouette error
r·(1 − cos(π/n)) is 3·10⁻⁴ r, under half a pixel for circles up to 1600
pixels across.

Texture coordinates (clause 14's "texture is pasted on the bounding square"
reading, as for the Cylinder caps of X3D-NOTES section 2): Disk2D and
ArcClose2D s = ½ + x/2r, t = ½ + y/2r with r the (outer) radius, i.e. the
square around the full circle; Rectangle2D s = ½ + x/sx, t = ½ + y/sy (the
texture fills the rectangle); TriangleSet2D gets the IndexedFaceSet default
(bounding box, X3D-NOTES section 2), applied by :func:`x3dtrace.geometry.tessellate.tessellate`.

The functions see plain numbers and arrays and raise
:class:`~x3dtrace.model.errors.GeometryError` naming the field at fault.
"""

from __future__ import annotations

import math

import numpy as np

from x3dtrace.geometry.mesh import LocalMesh
from x3dtrace.model.errors import GeometryError

__all__ = ["DEFAULT_SEGMENTS", "arc_close2d", "arc_points", "arc_sweep", "disk2d",
           "rectangle2d", "triangle_set2d"]

#: Polygon sides per full turn of a circle or arc.
DEFAULT_SEGMENTS = 128

_UP = np.array([0.0, 0.0, 1.0])


def arc_sweep(start_angle: float, end_angle: float) -> float:
    """Counter-clockwise angle from start to end in (0, 2π]; equal angles give 2π."""
    sweep = math.fmod(float(end_angle) - float(start_angle), 2 * math.pi)
    if sweep < 0:
        sweep += 2 * math.pi
    if sweep <= 1e-12 * 2 * math.pi:
        sweep = 2 * math.pi
    return sweep


def arc_points(radius: float, start_angle: float, end_angle: float,
               segments: int = DEFAULT_SEGMENTS) -> np.ndarray:
    """(k+1, 2) float64 points of the arc, both ends included (a full circle repeats its
    first point last); k = ceil(segments · sweep / 2π), at least 1."""
    sweep = arc_sweep(start_angle, end_angle)
    k = max(1, math.ceil(segments * sweep / (2 * math.pi) - 1e-9))
    angle = float(start_angle) + sweep * np.arange(k + 1) / k
    points = radius * np.stack([np.cos(angle), np.sin(angle)], axis=1)
    if sweep == 2 * math.pi:
        points[-1] = points[0]          # exactly closed
    return points


def _mesh(xy: np.ndarray, triangles: np.ndarray, uv: np.ndarray | None, solid: bool) -> LocalMesh:
    """LocalMesh of 2D points (n,2), triangles (t,3) made counter-clockwise, normals +z."""
    positions = np.concatenate([xy, np.zeros((len(xy), 1))], axis=1)
    triangles = np.asarray(triangles, np.int64).reshape(-1, 3)
    if len(triangles):
        p = xy[triangles]
        area2 = ((p[:, 1, 0] - p[:, 0, 0]) * (p[:, 2, 1] - p[:, 0, 1])
                 - (p[:, 1, 1] - p[:, 0, 1]) * (p[:, 2, 0] - p[:, 0, 0]))
        scale = np.maximum(np.abs(p - p[:, :1]).max(axis=(1, 2)), 1e-300)
        keep = np.abs(area2) > 1e-12 * scale * scale        # drop zero-area triangles
        triangles = triangles[keep]
        flip = area2[keep] < 0
        triangles[flip] = triangles[flip][:, [0, 2, 1]]
    normals = np.broadcast_to(_UP, (len(triangles), 3, 3)).copy()
    texcoords = uv[triangles] if uv is not None else None
    return LocalMesh(positions, triangles, normals, texcoords=texcoords, solid=bool(solid))


def _radius(value, field: str, allow_zero=False) -> float:
    r = float(value)
    if not math.isfinite(r) or r < 0 or (r == 0 and not allow_zero):
        raise GeometryError(field, f"must be {'≥' if allow_zero else '>'} 0, got {r:g}")
    return r


def _square_uv(xy: np.ndarray, radius: float) -> np.ndarray:
    return 0.5 + xy / (2.0 * radius)


def disk2d(inner_radius: float = 0.0, outer_radius: float = 1.0, solid: bool = False,
           segments: int = DEFAULT_SEGMENTS) -> LocalMesh:
    """Disk2D: a fan (innerRadius 0) or an annulus of ``segments`` quads.

    innerRadius = outerRadius is a circle line (:mod:`x3dtrace.geometry.lines`): the
    triangle mesh is empty.  Raises GeometryError unless
    0 ≤ innerRadius ≤ outerRadius, outerRadius > 0.
    """
    outer = _radius(outer_radius, "outerRadius")
    inner = _radius(inner_radius, "innerRadius", allow_zero=True)
    if inner > outer:
        raise GeometryError("innerRadius", f"must be ≤ outerRadius ({outer:g}), got {inner:g}")
    if inner == outer:
        return LocalMesh.empty(bool(solid))
    angle = 2 * math.pi * np.arange(segments) / segments
    rim = np.stack([np.cos(angle), np.sin(angle)], axis=1)
    k = np.arange(segments)
    k1 = (k + 1) % segments
    if inner == 0:
        xy = np.vstack([[0.0, 0.0], outer * rim])
        triangles = np.stack([np.zeros(segments, np.int64), 1 + k, 1 + k1], axis=1)
    else:
        xy = np.vstack([outer * rim, inner * rim])       # outer ring 0..n-1, inner n..2n-1
        triangles = np.concatenate([np.stack([k, k1, segments + k1], axis=1),
                                    np.stack([k, segments + k1, segments + k], axis=1)])
    return _mesh(xy, triangles, _square_uv(xy, outer), solid)


def arc_close2d(radius: float = 1.0, start_angle: float = 0.0, end_angle: float = math.pi / 2,
                closure_type: str = "PIE", solid: bool = False,
                segments: int = DEFAULT_SEGMENTS) -> LocalMesh:
    """ArcClose2D: the arc closed through the centre (PIE, a fan from the centre) or by
    the chord (CHORD, a fan from the arc's first point).  Raises GeometryError for
    radius ≤ 0 or another closureType."""
    r = _radius(radius, "radius")
    kind = str(closure_type).strip().upper()
    if kind not in ("PIE", "CHORD"):
        raise GeometryError("closureType", f"must be \"PIE\" or \"CHORD\", got {closure_type!r}")
    arc = arc_points(r, start_angle, end_angle, segments)
    k = np.arange(len(arc) - 1)
    if kind == "PIE":
        xy = np.vstack([[0.0, 0.0], arc])
        triangles = np.stack([np.zeros(len(k), np.int64), 1 + k, 2 + k], axis=1)
    else:
        xy = arc
        j = np.arange(1, len(arc) - 1)
        triangles = np.stack([np.zeros(len(j), np.int64), j, j + 1], axis=1)
    return _mesh(xy, triangles, _square_uv(xy, r), solid)


def rectangle2d(size=(2.0, 2.0), solid: bool = False) -> LocalMesh:
    """Rectangle2D: two triangles centred on the origin; the texture fills it."""
    sx, sy = (float(v) for v in np.asarray(size, dtype=np.float64).reshape(2))
    if not (sx > 0 and sy > 0 and math.isfinite(sx) and math.isfinite(sy)):
        raise GeometryError("size", f"must be > 0, got {sx:g} {sy:g}")
    uv = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
    xy = (uv - 0.5) * np.array([sx, sy])
    return _mesh(xy, np.array([[0, 1, 2], [0, 2, 3]]), uv, solid)


def triangle_set2d(vertices, solid: bool = False) -> LocalMesh:
    """TriangleSet2D: ``vertices`` (n,2) in groups of three (a partial last group is
    ignored); every triangle faces +z.  Texture coordinates are left to the caller."""
    xy = np.asarray(vertices, dtype=np.float64)
    if xy.size == 0:
        return LocalMesh.empty(bool(solid))
    xy = xy.reshape(-1, 2)
    if not np.isfinite(xy).all():
        raise GeometryError("vertices", "has NaN or infinite coordinates")
    t = len(xy) // 3
    return _mesh(xy, np.arange(3 * t).reshape(-1, 3), None, solid)
