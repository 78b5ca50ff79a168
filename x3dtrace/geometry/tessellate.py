"""Geometry nodes → :class:`~x3dtrace.geometry.mesh.LocalMesh` in the node's local frame.

Box, Sphere, Cone and Cylinder are generated here as parametric grids with
exact normals and the standard's default texture coordinates (X3D-NOTES
section 2; +Y is the axis, as in X3D, so no axis conversion is needed).
Mesh nodes (IndexedFaceSet, triangle sets, strips, fans) are delegated to
:mod:`x3dtrace.geometry.meshes` with their fields read through the frame's values.

Every geometry node type finds its builder in one table, :data:`BUILDERS` (line and
point geometry: :data:`x3dtrace.geometry.lines.LINE_BUILDERS`).
How finely a curved primitive is cut is the caller's choice (``segments``);
:func:`segments_for_radius` picks it from the primitive's size on screen.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable

import numpy as np

from x3dtrace.geometry import meshes
from x3dtrace.geometry.mesh import LocalMesh
from x3dtrace.model.errors import GeometryError, X3DError, warn

#: Bounds on the number of segments around a curved primitive.
MIN_SEGMENTS = 8
MAX_SEGMENTS = 512


#: Largest normal error (radians) the shading criterion allows: about one 8-bit
#: level of a diffuse term, since d(N·L) ≤ δ and 255·δ ≤ 1.
SHADING_NORMAL_ERROR = 1.0 / 255.0
#: How much a ray's obliquity magnifies a facet's depth error α²/8 into a normal
#: error at the hit (tan of the viewing angle, ≈4 at 75°; measured on the
#: ellipsoid reference test, tests/reference/test_ellipsoid_normals.py).
OBLIQUITY = 4.0


#: Silhouette error target (pixels) of the adaptive choice; see flatten.DEFAULT_TOLERANCE_PX.
DEFAULT_TOLERANCE_PX = 0.1


def segments_for_radius(radius_px: float, tolerance_px: float = DEFAULT_TOLERANCE_PX,
                        anisotropy: float = 1.0) -> int:
    """Segments around a circle of ``radius_px`` pixels on screen.

    Two criteria, the stricter wins.  Silhouette: the polygon's sagitta
    ``r·(1 − cos(π/n))`` is at most ``tolerance_px``.  Shading, on primitives
    larger than a few pixels: a flat facet of angle α = 2π/n lies up to α²/8
    (relative) inside the surface, which an oblique ray turns into a normal
    error of about ``OBLIQUITY·α²/8``; that must stay under
    :data:`SHADING_NORMAL_ERROR`, with α shrunk further by the transform's
    ``anisotropy`` (largest ÷ smallest scale), which bends normals more.
    """
    if not np.isfinite(radius_px) or radius_px <= tolerance_px:
        return MIN_SEGMENTS
    half_angle = math.acos(max(-1.0, 1.0 - tolerance_px / radius_px))
    if half_angle <= 0.0:               # radius_px ≳ 1e17: 1 − tolerance/radius rounds to 1
        return MAX_SEGMENTS
    n = math.pi / half_angle
    if radius_px >= 4.0:
        alpha = math.sqrt(8 * SHADING_NORMAL_ERROR / OBLIQUITY)
        n = max(n, 2 * math.pi / alpha * max(1.0, min(anisotropy, 8.0)))
    return int(min(MAX_SEGMENTS, max(MIN_SEGMENTS, math.ceil(n / 4) * 4)))


# -- primitives ------------------------------------------------------------------
def box(size, solid: bool = True) -> LocalMesh:
    """Box of ``size`` (3,): 12 triangles, flat normals, per-face texture coordinates."""
    sx, sy, sz = (float(v) for v in size)
    # Each face: outward normal, and the (u, v) axes that give the notes' s, t table.
    faces = [((0, 0, 1), (1, 0, 0), (0, 1, 0)), ((0, 0, -1), (-1, 0, 0), (0, 1, 0)),
             ((1, 0, 0), (0, 0, -1), (0, 1, 0)), ((-1, 0, 0), (0, 0, 1), (0, 1, 0)),
             ((0, 1, 0), (1, 0, 0), (0, 0, -1)), ((0, -1, 0), (1, 0, 0), (0, 0, 1))]
    half = np.array([sx, sy, sz]) / 2
    corners_st = np.array([(0, 0), (1, 0), (1, 1), (0, 1)], dtype=np.float64)
    positions, normals, texcoords = [], [], []
    for n, u, v in faces:
        n, u, v = (np.array(a, dtype=np.float64) for a in (n, u, v))
        quad = [(n + (2 * s - 1) * u + (2 * t - 1) * v) * half for s, t in corners_st]
        positions.extend(quad)
        normals.append(n)
        texcoords.append(corners_st)
    positions = np.array(positions)
    quads = np.arange(24).reshape(6, 4)
    triangles = np.concatenate([quads[:, [0, 1, 2]], quads[:, [0, 2, 3]]])
    face_of = np.concatenate([np.arange(6), np.arange(6)])
    tri_normals = np.repeat(np.array(normals)[face_of][:, None, :], 3, axis=1)
    st = np.concatenate(texcoords)
    return LocalMesh(positions, triangles, tri_normals, texcoords=st[triangles], solid=solid)


def _grid_triangles(rows: int, cols: int, skip_top=False, skip_bottom=False) -> np.ndarray:
    """Triangles of a (rows+1)×(cols+1) vertex grid, row-major, two per cell."""
    r, c = np.meshgrid(np.arange(rows), np.arange(cols), indexing="ij")
    v00 = (r * (cols + 1) + c).ravel()
    v01, v10 = v00 + 1, v00 + cols + 1
    v11 = v10 + 1
    upper = np.stack([v00, v10, v11], axis=1)
    lower = np.stack([v00, v11, v01], axis=1)
    keep_upper = np.ones(len(v00), bool)
    keep_lower = np.ones(len(v00), bool)
    if skip_top:        # row 0 collapses to a point: one triangle per cell
        keep_lower &= r.ravel() != 0
    if skip_bottom:
        keep_upper &= r.ravel() != rows - 1
    return np.concatenate([upper[keep_upper], lower[keep_lower]])


def _outward(positions, triangles, normals):
    """Flip triangles whose winding disagrees with their corner normals."""
    p = positions[triangles]
    ng = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    flip = np.einsum("ij,ij->i", ng, normals[triangles].sum(axis=1)) < 0
    triangles = triangles.copy()
    triangles[flip] = triangles[flip][:, [0, 2, 1]]
    return triangles


def _azimuth(segments: int):
    """s ∈ [0, 1] around the axis, and sin φ, cos φ with x = sin φ, z = cos φ.

    X3D-NOTES section 2: s = ½ + atan2(x, z)/(2π), seam at the back (−Z).  The
    seam's two columns (φ = −π and π) get bit-identical positions, so the
    surface is watertight there (sin(±π) = ±1.2e-16 would open a crack).
    """
    s = np.linspace(0.0, 1.0, segments + 1)
    phi = 2 * np.pi * (s - 0.5)
    sp, cp = np.sin(phi), np.cos(phi)
    sp[-1], cp[-1] = sp[0], cp[0]
    return s, phi, sp, cp


def sphere(radius: float, segments: int, solid: bool = True) -> LocalMesh:
    """UV sphere: ``segments`` around +Y, ``segments/2`` rings; exact normals p/r."""
    rings = max(2, segments // 2)
    s, _, sin_phi, cos_phi = _azimuth(segments)
    t = np.linspace(1.0, 0.0, rings + 1)            # t = 1 − θ/π, θ = 0 at +Y
    theta = (1.0 - t) * np.pi
    st = np.sin(theta)[:, None]
    st[0] = st[-1] = 0.0                            # the poles exactly on the axis
    unit = np.stack(np.broadcast_arrays(st * sin_phi[None, :], np.cos(theta)[:, None],
                                        st * cos_phi[None, :]), axis=-1).reshape(-1, 3)
    positions = unit * radius
    uv = np.stack(np.broadcast_arrays(s[None, :], t[:, None]), axis=-1).reshape(-1, 2)
    triangles = _grid_triangles(rings, segments, skip_top=True, skip_bottom=True)
    triangles = _outward(positions, triangles, unit)
    return LocalMesh(positions, triangles, unit[triangles], texcoords=uv[triangles], solid=solid)


def _disk(radius, y, segments, up: bool):
    """Cap of a cylinder or cone: centre + rim fan, normal ±Y, cap texcoords."""
    _, phi, sin_phi, cos_phi = _azimuth(segments)
    rim = np.stack([radius * sin_phi, np.full_like(phi, y), radius * cos_phi], axis=1)
    positions = np.vstack([[0.0, y, 0.0], rim[:-1]])
    k = np.arange(segments)
    triangles = np.stack([np.zeros(segments, np.int64), 1 + k, 1 + (k + 1) % segments], axis=1)
    normal = np.array([0.0, 1.0 if up else -1.0, 0.0])
    normals = np.broadcast_to(normal, (segments + 1, 3))
    triangles = _outward(positions, triangles, normals)
    sign = -1.0 if up else 1.0           # top t = ½ − z/2r, bottom t = ½ + z/2r
    uv = np.stack([0.5 + positions[:, 0] / (2 * radius), 0.5 + sign * positions[:, 2] / (2 * radius)],
                  axis=1)
    return positions, triangles, normals, uv


#: Rows of a cone's side: the apex triangles' interpolated normals err by up to
#: π/segments, so the side is cut into rings and that error is confined to the
#: top row (measured against the analytic cone: 23 % of pixels > 1 level with one
#: row at 72 segments, 0.17 % with 32; tests/reference/test_analytic.py).
CONE_ROWS = 32


def _side(radius_bottom, radius_top, height, segments, rows=1):
    """Side of a cylinder (equal radii) or cone (top radius 0): exact normals.

    ``rows`` rings from top to bottom; the normal is constant along each
    generator line, so only a cone's apex row approximates it.
    """
    s, phi, sin_phi, cos_phi = _azimuth(segments)
    half = height / 2
    t = np.linspace(1.0, 0.0, rows + 1)               # top ring first
    radii = radius_top + (radius_bottom - radius_top) * (1.0 - t)
    y = -half + height * t
    positions = np.stack(np.broadcast_arrays(radii[:, None] * sin_phi[None, :], y[:, None],
                                             radii[:, None] * cos_phi[None, :]),
                         axis=-1).reshape(-1, 3)
    slope = (radius_bottom - radius_top) / height if height > 0 else 0.0
    normals = np.stack(np.broadcast_arrays(sin_phi[None, :], np.full((rows + 1, 1), slope),
                                           cos_phi[None, :]), axis=-1).reshape(-1, 3).copy()
    if radius_top == 0.0:
        # The apex is one point per segment; give it the segment's middle azimuth.
        mid = phi + np.pi / segments
        normals[: segments + 1] = np.stack([np.sin(mid), np.full_like(mid, slope), np.cos(mid)], 1)
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    uv = np.stack(np.broadcast_arrays(s[None, :], t[:, None]), axis=-1).reshape(-1, 2)
    triangles = _grid_triangles(rows, segments, skip_top=radius_top == 0.0)
    triangles = _outward(positions, triangles, normals)
    return positions, triangles, normals, uv


def _join(parts, solid=True) -> LocalMesh:
    if not parts:
        return LocalMesh.empty(solid)
    positions, triangles, normals, uvs, offset = [], [], [], [], 0
    for p, tri, n, uv in parts:
        positions.append(p)
        triangles.append(tri + offset)
        normals.append(n[tri])
        uvs.append(uv[tri])
        offset += len(p)
    tri = np.concatenate(triangles)
    return LocalMesh(np.concatenate(positions), tri, np.concatenate(normals),
                     texcoords=np.concatenate(uvs), solid=solid)


def cylinder(radius, height, segments, side=True, top=True, bottom=True, solid=True):
    parts = []
    if side:
        parts.append(_side(radius, radius, height, segments))
    if top:
        parts.append(_disk(radius, height / 2, segments, up=True))
    if bottom:
        parts.append(_disk(radius, -height / 2, segments, up=False))
    return _join(parts, solid)


def cone(bottom_radius, height, segments, side=True, bottom=True, solid=True):
    parts = []
    if side:
        parts.append(_side(bottom_radius, 0.0, height, segments, CONE_ROWS))
    if bottom:
        parts.append(_disk(bottom_radius, -height / 2, segments, up=False))
    return _join(parts, solid)


# -- dispatch --------------------------------------------------------------------
@dataclasses.dataclass(frozen=True)
class Builder:
    """How one geometry node type becomes a :class:`LocalMesh` (see :data:`BUILDERS`).

    build(node, values, segments) -> LocalMesh; may raise GeometryError (field named)
    radius(node, values) -> float : a curved primitive's largest radius, from which
        ``segments`` is chosen; None for nodes that do not use ``segments``
    triangles(node, values, segments) -> int : at least as many triangles as ``build``
        makes, read from the field values' lengths without building anything (the memory
        budget is charged with it before tessellating: :func:`triangle_bound`); None for a
        node whose count is not known beforehand (Text)
    """

    build: Callable
    radius: Callable | None = None
    triangles: Callable | None = None


def curved_radius(node, values) -> float:
    """The largest radius of a curved primitive (for choosing ``segments``)."""
    return BUILDERS[node.type_name].radius(node, values)


def triangle_bound(node, values, segments: int) -> int | None:
    """At least as many triangles as :func:`tessellate` makes of ``node`` (None: not
    known beforehand), from the lengths of its fields only: what the memory budget is
    charged with before the mesh is built (:mod:`x3dtrace.model.memory`)."""
    builder = BUILDERS.get(node.type_name)
    if builder is None:
        return 0
    if builder.triangles is None:
        return None
    return int(builder.triangles(node, values, segments))


def _length(node, values, field, child_field=None) -> int:
    """Entries of an MF field (of the child node in ``field`` when ``child_field``)."""
    value = values.get(node, field) if field in node.values else None
    if child_field is not None:
        value = None if value is None else values.get(value, child_field)
    return 0 if value is None else len(value)


def _polygon_triangles(index) -> int:
    """Triangles of the −1-separated polygons (or strips, fans) of ``index``: k − 2 for a
    run of k ≥ 3 entries (what fan, ear-clipping and strip triangulation all make)."""
    idx = np.asarray(index).reshape(-1)
    if idx.size == 0:
        return 0
    cuts = np.concatenate([[-1], np.flatnonzero(idx < 0), [idx.size]])
    return int(np.maximum(np.diff(cuts) - 3, 0).sum())


def _ifs_triangles(node, values, segments) -> int:
    return _polygon_triangles(values.get(node, "coordIndex"))


def _index_triangles(per_three: bool):
    def count(node, values, segments) -> int:
        index = values.get(node, "index")
        return len(index) // 3 if per_three else _polygon_triangles(index)
    return count


def _points_triangles(per: int, made: int):
    """``made`` triangles per ``per`` coord points (TriangleSet 1 per 3, QuadSet 2 per 4)."""
    return lambda node, values, segments: made * (_length(node, values, "coord", "point")
                                                 // per)


def _run_triangles(count_field: str):
    """Strips and fans: k − 2 triangles per run of k points (``stripCount``, ``fanCount``),
    and never more than the points (the builder refuses counts that sum to more)."""
    def count(node, values, segments) -> int:
        runs = np.asarray(values.get(node, count_field)).reshape(-1)
        made = int(np.maximum(runs.astype(np.int64) - 2, 0).sum()) if runs.size else 0
        return min(made, _length(node, values, "coord", "point"))
    return count


def _elevation_triangles(node, values, segments) -> int:
    nx, nz = int(values.get(node, "xDimension")), int(values.get(node, "zDimension"))
    cells = max(nx - 1, 0) * max(nz - 1, 0)
    return 2 * min(cells, _length(node, values, "height"))       # the builder needs nx·nz heights


def _extrusion_triangles(node, values, segments) -> int:
    cross, spine = _length(node, values, "crossSection"), _length(node, values, "spine")
    return 2 * cross * spine + 2 * cross                          # the body and two caps


def _positive(node, values, field):
    value = values.get(node, field)
    arr = np.atleast_1d(np.asarray(value, dtype=np.float64))
    if np.any(arr <= 0):
        raise X3DError(f"must be > 0, got {' '.join(f'{v:g}' for v in arr)}", node.loc,
                       node.label(), field)
    return value


def tessellate(node, values, segments: int) -> LocalMesh:
    """The :class:`LocalMesh` of geometry ``node`` with field values ``values`` (None for
    a node type without a builder)."""
    builder = BUILDERS.get(node.type_name)
    if builder is None:
        return None
    try:
        mesh = builder.build(node, values, segments)
    except GeometryError as exc:
        raise X3DError(exc.reason, node.loc, node.label(), exc.field) from None
    if mesh.texcoords is None and mesh.n_triangles:
        # No TextureCoordinate: the standard's default, the local bounding box
        # (X3D-NOTES section 2), for IndexedFaceSet and the triangle sets alike.
        uv = meshes.bbox_texcoords(mesh.positions)[mesh.triangles]
        mesh = dataclasses.replace(mesh, texcoords=uv)
    return mesh


def _box(node, values, segments):
    return box(_positive(node, values, "size"), values.get(node, "solid"))


def _sphere(node, values, segments):
    return sphere(_positive(node, values, "radius"), segments, values.get(node, "solid"))


def _cylinder(node, values, segments):
    get = values.get
    return cylinder(_positive(node, values, "radius"), _positive(node, values, "height"),
                    segments, get(node, "side"), get(node, "top"), get(node, "bottom"),
                    get(node, "solid"))


def _cone(node, values, segments):
    get = values.get
    return cone(_positive(node, values, "bottomRadius"), _positive(node, values, "height"),
                segments, get(node, "side"), get(node, "bottom"), get(node, "solid"))


def _sphere_radius(node, values) -> float:
    return float(values.get(node, "radius"))


def _cone_radius(node, values) -> float:
    return max(float(values.get(node, "bottomRadius")), float(values.get(node, "height")) / 2)


def _cylinder_radius(node, values) -> float:
    return max(float(values.get(node, "radius")), float(values.get(node, "height")) / 2)


def _child_array(node, values, field, child_field):
    child = values.get(node, field)
    if child is None:
        return None, None
    return np.asarray(values.get(child, child_field), dtype=np.float64), child


def texcoord_node(node, values):
    """The node giving a geometry's texture coordinates (a MultiTextureCoordinate's
    first stage), or None."""
    child = values.get(node, "texCoord") if "texCoord" in node.values else None
    if child is not None and child.type_name == "MultiTextureCoordinate":
        stages = values.get(child, "texCoord")
        child = stages[0] if stages else None
    return child


def _texcoords(node, values):
    """(t, 2) float64 explicit texture coordinates of a geometry node, or None (the
    default mapping).  A TextureCoordinateGenerator in COORD mode gives the local
    vertex coordinates' x and y (ISO/IEC 19775-1 18.4.8), indexed like ``coord``;
    Castle's BOUNDS is the default mapping; camera-space modes are applied per hit."""
    child = texcoord_node(node, values)
    if child is None:
        return None
    if child.type_name == "TextureCoordinateGenerator":
        if str(values.get(child, "mode")).upper() == "COORD" and "coord" in node.values:
            points, _ = _child_array(node, values, "coord", "point")
            return None if points is None else np.ascontiguousarray(points[:, :2])
        return None
    if child.type_name != "TextureCoordinate":
        return None
    return np.asarray(values.get(child, "point"), dtype=np.float64)


def _common(node, values):
    """Keyword arguments shared by every mesh builder of :mod:`meshes`."""
    get = values.get
    colors, _ = _child_array(node, values, "color", "color")
    normals, _ = _child_array(node, values, "normal", "vector")
    texcoords = _texcoords(node, values)
    return dict(ccw=get(node, "ccw"), solid=get(node, "solid"), normals=normals,
                normal_per_vertex=get(node, "normalPerVertex"), colors=colors,
                color_per_vertex=get(node, "colorPerVertex"), texcoords=texcoords)


#: Largest coordinate whose squares stay finite in float64 (edge lengths, areas):
#: triangles with larger ones are degenerate to the mesh builders and drop out.
MAX_COORDINATE = 1e150


def _points(node, values):
    points, coord = _child_array(node, values, "coord", "point")
    if points is None:
        return np.zeros((0, 3))
    points = points.reshape(-1, 3)
    if len(points) and not (np.abs(points).max() <= MAX_COORDINATE):
        count = int(np.sum(~(np.abs(points).max(axis=1) <= MAX_COORDINATE)))
        warn(f"{count} point(s) beyond {MAX_COORDINATE:g}: the triangles using them "
             "overflow double precision and are not drawn", coord.loc, coord.label(), "point")
    return points


def _ifs(node, values):
    get = values.get
    kw = _common(node, values)
    return meshes.indexed_face_set(
        _points(node, values), np.asarray(get(node, "coordIndex")), convex=get(node, "convex"),
        crease_angle=get(node, "creaseAngle"), normal_index=np.asarray(get(node, "normalIndex")),
        color_index=np.asarray(get(node, "colorIndex")),
        tex_coord_index=np.asarray(get(node, "texCoordIndex")), **kw)


def _indexed(fn):
    return lambda node, values: fn(_points(node, values), np.asarray(values.get(node, "index")),
                                   **_common(node, values))


# -- issue 8 geometry: dispatch helpers (the builders live in their own modules) --------
def _font_style(node, values) -> dict:
    """FontStyle fields of a Text node as keyword arguments of :func:`text.text_mesh`."""
    get = values.get
    style = get(node, "fontStyle")
    if style is None or style.type_name != "FontStyle":
        return {}
    return dict(family=get(style, "family"), style=get(style, "style"), size=get(style, "size"),
                spacing=get(style, "spacing"), justify=get(style, "justify"),
                horizontal=get(style, "horizontal"), left_to_right=get(style, "leftToRight"),
                top_to_bottom=get(style, "topToBottom"))


def _text(node, values):
    from x3dtrace.geometry import text
    from x3dtrace.model.errors import warn
    get = values.get
    try:
        return text.text_mesh(get(node, "string"), length=get(node, "length"),
                              max_extent=get(node, "maxExtent"), solid=get(node, "solid"),
                              **_font_style(node, values))
    except text.FontNotFound as exc:
        warn(f"{exc}; the text is not drawn", node.loc, node.label())
        return LocalMesh.empty(get(node, "solid"))


def _extrusion(node, values):
    from x3dtrace.geometry.extrusion import extrusion
    get = values.get
    return extrusion(get(node, "crossSection"), get(node, "spine"), get(node, "scale"),
                     get(node, "orientation"), begin_cap=get(node, "beginCap"),
                     end_cap=get(node, "endCap"), ccw=get(node, "ccw"), convex=get(node, "convex"),
                     crease_angle=get(node, "creaseAngle"), solid=get(node, "solid"))


def _elevation_grid(node, values):
    from x3dtrace.geometry.elevation import elevation_grid
    get = values.get
    return elevation_grid(get(node, "height"), get(node, "xDimension"), get(node, "zDimension"),
                          get(node, "xSpacing"), get(node, "zSpacing"),
                          crease_angle=get(node, "creaseAngle"), **_common(node, values))


def _quad_set(node, values):
    from x3dtrace.geometry.elevation import quad_set
    return quad_set(_points(node, values), **_common(node, values))


def _indexed_quad_set(node, values):
    from x3dtrace.geometry.elevation import indexed_quad_set
    return indexed_quad_set(_points(node, values), np.asarray(values.get(node, "index")),
                            **_common(node, values))


def g2_segments() -> int:
    """Sides of Geometry2D's curved outlines (:data:`x3dtrace.geometry.geometry2d.
    DEFAULT_SEGMENTS`)."""
    from x3dtrace.geometry.geometry2d import DEFAULT_SEGMENTS
    return DEFAULT_SEGMENTS


def _geometry2d(name):
    from x3dtrace.geometry import geometry2d as g2
    builders = {
        "ArcClose2D": lambda n, get: g2.arc_close2d(
            get(n, "radius"), get(n, "startAngle"), get(n, "endAngle"), get(n, "closureType"),
            get(n, "solid")),
        "Disk2D": lambda n, get: g2.disk2d(get(n, "innerRadius"), get(n, "outerRadius"),
                                           get(n, "solid")),
        "Rectangle2D": lambda n, get: g2.rectangle2d(get(n, "size"), get(n, "solid")),
        "TriangleSet2D": lambda n, get: g2.triangle_set2d(get(n, "vertices"), get(n, "solid")),
    }
    return lambda node, values: builders[name](node, values.get)


def _fixed(build, triangles=None):
    """A :class:`Builder` for a node whose mesh does not depend on ``segments``."""
    return Builder(lambda node, values, segments: build(node, values), None, triangles)


def _constant(n: int):
    return lambda node, values, segments: n


#: The one place a geometry node type (role "geometry" in :mod:`x3dtrace.model.nodes`)
#: finds its mesh builder; line and point geometry is in :data:`x3dtrace.geometry.lines.
#: LINE_BUILDERS` instead.
BUILDERS: dict[str, Builder] = {
    "Box": Builder(_box, None, _constant(12)),
    "Sphere": Builder(_sphere, _sphere_radius,
                      lambda n, v, segments: 2 * max(2, segments // 2) * segments),
    "Cylinder": Builder(_cylinder, _cylinder_radius, lambda n, v, segments: 4 * segments),
    "Cone": Builder(_cone, _cone_radius, lambda n, v, segments: (2 * CONE_ROWS + 1) * segments),
    "IndexedFaceSet": _fixed(_ifs, _ifs_triangles),
    "TriangleSet": _fixed(lambda n, v: meshes.triangle_set(_points(n, v), **_common(n, v)),
                          _points_triangles(3, 1)),
    "IndexedTriangleSet": _fixed(_indexed(meshes.indexed_triangle_set), _index_triangles(True)),
    "TriangleStripSet": _fixed(lambda n, v: meshes.triangle_strip_set(
        _points(n, v), np.asarray(v.get(n, "stripCount")), **_common(n, v)),
        _run_triangles("stripCount")),
    "IndexedTriangleStripSet": _fixed(_indexed(meshes.indexed_triangle_strip_set),
                                      _index_triangles(False)),
    "TriangleFanSet": _fixed(lambda n, v: meshes.triangle_fan_set(
        _points(n, v), np.asarray(v.get(n, "fanCount")), **_common(n, v)),
        _run_triangles("fanCount")),
    "IndexedTriangleFanSet": _fixed(_indexed(meshes.indexed_triangle_fan_set),
                                    _index_triangles(False)),
    "Text": _fixed(_text),
    "Extrusion": _fixed(_extrusion, _extrusion_triangles),
    "ElevationGrid": _fixed(_elevation_grid, _elevation_triangles),
    "QuadSet": _fixed(_quad_set, _points_triangles(4, 2)),
    "IndexedQuadSet": _fixed(_indexed_quad_set, lambda n, v, segments:
                             2 * (len(v.get(n, "index")) // 4)),
    **{name: _fixed(_geometry2d(name), triangles) for name, triangles in (
        ("ArcClose2D", _constant(2 * g2_segments())), ("Disk2D", _constant(2 * g2_segments())),
        ("Rectangle2D", _constant(2)),
        ("TriangleSet2D", lambda n, v, segments: len(v.get(n, "vertices")) // 3))},
}
#: Curved primitives: their ``segments`` are chosen from their size on screen.
CURVED = frozenset(name for name, builder in BUILDERS.items() if builder.radius is not None)
