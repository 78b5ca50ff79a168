"""Line and point geometry → :class:`LineMesh`, for an overlay pass that draws it.

X3D line and point geometry has no area, so it never becomes triangles: a ray
tracer draws it in a separate pass (projected segments and points, depth
tested against the traced surfaces).  This module turns the nodes into plain
arrays in the node's local frame; the renderer transforms them like triangles.

Nodes: IndexedLineSet, LineSet, PointSet (clause 11), Arc2D, Circle2D,
Polyline2D, Polypoint2D and Disk2D with innerRadius = outerRadius (clause 14,
in z = 0).  :func:`line_mesh` returns ``None`` for every other node type.

Colour (clause 11.4.10 IndexedLineSet, 11.4.11 LineSet, 11.4.12 PointSet):
with a Color/ColorRGBA node the colours are per vertex (LineSet, PointSet,
IndexedLineSet colorPerVertex TRUE: colorIndex mirrors coordIndex, or
coordIndex itself when empty) or per polyline (IndexedLineSet colorPerVertex
FALSE: colorIndex[i], or i when empty).  Without one, ``*_colors`` is None and
the overlay uses the Material's emissiveColor (white for a shape without
Material): lines and points are unlit and untextured.

Segments of curves: :data:`x3dtrace.geometry.geometry2d.DEFAULT_SEGMENTS` per full turn.
Problems with the data raise :class:`~x3dtrace.model.errors.GeometryError`.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from x3dtrace.geometry import geometry2d as g2
from x3dtrace.model.errors import GeometryError

__all__ = ["LINE_BUILDERS", "LINE_NODES", "LineMesh", "indexed_line_set", "line_mesh", "line_set", "point_set",
           "polyline2d"]


@dataclasses.dataclass(frozen=True, eq=False)
class LineMesh:
    """Straight segments and points of one geometry node in its local frame.

    segments       : (n, 2, 3) float64  the two end points of each segment
    segment_colors : (n, 2, 4) float64 or None  RGBA at each end (Color gives alpha 1)
    points         : (m, 3) float64  points to draw (PointSet, Polypoint2D)
    point_colors   : (m, 4) float64 or None
    """

    segments: np.ndarray
    segment_colors: np.ndarray | None
    points: np.ndarray
    point_colors: np.ndarray | None

    def __post_init__(self):
        for name in ("segments", "segment_colors", "points", "point_colors"):
            value = getattr(self, name)
            if value is not None:
                value.flags.writeable = False

    @property
    def n_segments(self) -> int:
        return int(self.segments.shape[0])

    @property
    def n_points(self) -> int:
        return int(self.points.shape[0])

    @staticmethod
    def of_segments(segments, colors=None) -> "LineMesh":
        return LineMesh(np.asarray(segments, np.float64).reshape(-1, 2, 3),
                        None if colors is None else np.asarray(colors, np.float64),
                        np.zeros((0, 3)), None)

    @staticmethod
    def of_points(points, colors=None) -> "LineMesh":
        return LineMesh(np.zeros((0, 2, 3)), None, np.asarray(points, np.float64).reshape(-1, 3),
                        None if colors is None else np.asarray(colors, np.float64))


# -- plain arrays --------------------------------------------------------------------
def _points3(points, field="coord") -> np.ndarray:
    pts = np.asarray(points, dtype=np.float64)
    if pts.size == 0:
        return np.zeros((0, 3))
    pts = pts.reshape(-1, pts.shape[-1]) if pts.ndim > 1 else pts.reshape(-1, 3)
    if pts.shape[1] == 2:
        pts = np.concatenate([pts, np.zeros((len(pts), 1))], axis=1)
    if pts.shape[1] != 3:
        raise GeometryError(field, f"expected (n, 3) points, got shape {pts.shape}")
    if not np.isfinite(pts).all():
        raise GeometryError(field, "has NaN or infinite coordinates")
    return pts


def _rgba(colors) -> np.ndarray | None:
    if colors is None:
        return None
    arr = np.asarray(colors, dtype=np.float64)
    if arr.size == 0:
        return np.zeros((0, 4))
    if arr.ndim != 2 or arr.shape[1] not in (3, 4):
        raise GeometryError("color", f"expected (c, 3) or (c, 4) colours, got shape {arr.shape}")
    if arr.shape[1] == 3:
        arr = np.concatenate([arr, np.ones((len(arr), 1))], axis=1)
    return arr


def _ints(values, field: str) -> np.ndarray:
    arr = np.asarray(values)
    if arr.size == 0:
        return np.zeros(0, np.int64)
    if arr.dtype.kind == "f" and not np.all(arr == np.round(arr)):
        raise GeometryError(field, "expected integer values")
    return arr.astype(np.int64).reshape(-1)


def _check(index: np.ndarray, size: int, field: str, target: str, separators: bool) -> None:
    low = -1 if separators else 0
    if index.size and (int(index.min()) < low or int(index.max()) >= size):
        bad = int(np.argmax((index < low) | (index >= size)))
        raise GeometryError(field, f"value {int(index[bad])} at position {bad} is outside "
                                   f"{target} ({size} values)")


def _lookup(colors: np.ndarray, index: np.ndarray, field: str) -> np.ndarray:
    _check(index, len(colors), field, "color", separators=False)
    return colors[index]


def indexed_line_set(points, coord_index, colors=None, color_index=None,
                     color_per_vertex=True) -> LineMesh:
    """IndexedLineSet: polylines of ``coord_index`` (k,) separated by -1.

    points (n,3); colors (c,3)/(c,4) or None; color_index as described in the
    module docstring.  A polyline of one point draws nothing.
    """
    pts = _points3(points)
    ci = _ints(coord_index, "coordIndex")
    _check(ci, len(pts), "coordIndex", "coord", separators=True)
    # A segment joins positions p and p+1 of coordIndex when neither is -1.
    pos = np.flatnonzero((ci[:-1] >= 0) & (ci[1:] >= 0)) if ci.size > 1 else np.zeros(0, np.int64)
    segments = pts[np.stack([ci[pos], ci[pos + 1]], axis=1)] if pos.size else np.zeros((0, 2, 3))
    rgba = _rgba(colors)
    seg_colors = None
    if rgba is not None:
        cx = _ints(color_index, "colorIndex") if color_index is not None else np.zeros(0, np.int64)
        if color_per_vertex:
            source = ci if cx.size == 0 else cx
            if source.size < ci.size:
                raise GeometryError("colorIndex", f"has {cx.size} entries but coordIndex has "
                                                  f"{ci.size}; it must mirror coordIndex")
            ends = np.stack([source[pos], source[pos + 1]], axis=1)
            seg_colors = _lookup(rgba, ends.reshape(-1), "colorIndex").reshape(-1, 2, 4)
        else:
            # Polyline number of each segment: runs of coordIndex between -1s.
            starts = (ci >= 0) & np.concatenate([[True], ci[:-1] == -1])
            line_of = (np.cumsum(starts) - 1)[pos]
            if cx.size and line_of.size and int(line_of.max()) >= cx.size:
                raise GeometryError("colorIndex", f"has {cx.size} entries but there are "
                                                  f"{int(line_of.max()) + 1} polylines")
            per_line = line_of if cx.size == 0 else cx[line_of]
            one = _lookup(rgba, per_line, "colorIndex")
            seg_colors = np.repeat(one[:, None, :], 2, axis=1)
    return LineMesh.of_segments(segments, seg_colors)


def line_set(points, vertex_count, colors=None) -> LineMesh:
    """LineSet: consecutive points form polylines of ``vertex_count`` (each ≥ 2) points;
    colours per vertex (by point number)."""
    pts = _points3(points)
    counts = _ints(vertex_count, "vertexCount")
    if counts.size and int(counts.min()) < 2:
        raise GeometryError("vertexCount", f"value {int(counts.min())} is less than 2")
    if int(counts.sum()) > len(pts):
        raise GeometryError("vertexCount", f"sums to {int(counts.sum())} vertices but coord has "
                                           f"{len(pts)} points")
    starts = np.cumsum(counts) - counts
    nseg = counts - 1
    local = np.arange(int(nseg.sum())) - np.repeat(np.cumsum(nseg) - nseg, nseg)
    first = np.repeat(starts, nseg) + local
    ends = np.stack([first, first + 1], axis=1)
    rgba = _rgba(colors)
    seg_colors = None
    if rgba is not None:
        seg_colors = _lookup(rgba, ends.reshape(-1), "color").reshape(-1, 2, 4)
    return LineMesh.of_segments(pts[ends] if ends.size else np.zeros((0, 2, 3)), seg_colors)


def point_set(points, colors=None) -> LineMesh:
    """PointSet (or Polypoint2D): every point, colours per point."""
    pts = _points3(points)
    rgba = _rgba(colors)
    if rgba is not None:
        rgba = _lookup(rgba, np.arange(len(pts)), "color")
    return LineMesh.of_points(pts, rgba)


def polyline2d(points, closed: bool = False) -> LineMesh:
    """One polyline through 2D ``points`` (n,2) in z = 0 (``closed`` joins last to first)."""
    pts = _points3(points, "lineSegments")
    if len(pts) < 2:
        return LineMesh.of_segments(np.zeros((0, 2, 3)))
    ends = np.stack([pts[:-1], pts[1:]], axis=1)
    if closed:
        ends = np.concatenate([ends, np.stack([pts[-1:], pts[:1]], axis=1)])
    return LineMesh.of_segments(ends)


# -- nodes ---------------------------------------------------------------------------
def _child(node, values, field, child_field):
    child = values.get(node, field)
    if child is None:
        return None
    return np.asarray(values.get(child, child_field), dtype=np.float64)


def _radius(node, values) -> float:
    radius = float(values.get(node, "radius"))
    if not radius > 0:
        raise GeometryError("radius", f"must be > 0, got {radius:g}")
    return radius


def _coord_points(node, values):
    points = _child(node, values, "coord", "point")
    return np.zeros((0, 3)) if points is None else points


def _disk2d(node, values, segments):
    inner, outer = float(values.get(node, "innerRadius")), float(values.get(node, "outerRadius"))
    if not (inner == outer and outer > 0):
        return None
    return polyline2d(g2.arc_points(outer, 0.0, 0.0, segments))


def _circle2d(node, values, segments):
    return polyline2d(g2.arc_points(_radius(node, values), 0.0, 0.0, segments))


def _arc2d(node, values, segments):
    return polyline2d(g2.arc_points(_radius(node, values), values.get(node, "startAngle"),
                                    values.get(node, "endAngle"), segments))


def _point_set(node, values, segments):
    return point_set(_coord_points(node, values), _child(node, values, "color", "color"))


def _line_set(node, values, segments):
    return line_set(_coord_points(node, values), values.get(node, "vertexCount"),
                    _child(node, values, "color", "color"))


def _indexed_line_set(node, values, segments):
    get = values.get
    return indexed_line_set(_coord_points(node, values), get(node, "coordIndex"),
                            _child(node, values, "color", "color"), get(node, "colorIndex"),
                            bool(get(node, "colorPerVertex")))


#: The one place a line or point geometry node type (roles "geometry" and "lines" in
#: :mod:`x3dtrace.model.nodes`) finds its builder: (node, values, segments) →
#: LineMesh, or None when the node draws no lines (a Disk2D is a circle line only
#: with innerRadius = outerRadius; otherwise it is a filled mesh of
#: :mod:`x3dtrace.geometry.tessellate`).
LINE_BUILDERS = {
    "IndexedLineSet": _indexed_line_set,
    "LineSet": _line_set,
    "PointSet": _point_set,
    "Arc2D": _arc2d,
    "Circle2D": _circle2d,
    "Polyline2D": lambda node, values, segments: polyline2d(values.get(node, "lineSegments")),
    "Polypoint2D": lambda node, values, segments: point_set(
        _points3(values.get(node, "point"), "point")),
    "Disk2D": _disk2d,
}
#: Node types :func:`line_mesh` draws (Disk2D only with innerRadius = outerRadius).
LINE_NODES = tuple(LINE_BUILDERS)


def line_mesh(node, values, segments: int = g2.DEFAULT_SEGMENTS) -> LineMesh | None:
    """The :class:`LineMesh` of a line or point geometry ``node`` at the frame's ``values``
    (an :class:`~x3dtrace.animation.values.FieldValues`), or None for any other node.

    Raises GeometryError (field named) for bad data; the caller adds the location.
    """
    builder = LINE_BUILDERS.get(node.type_name)
    return None if builder is None else builder(node, values, segments)
